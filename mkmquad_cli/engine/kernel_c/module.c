/* The module _mkmquad_engine: the engine's compiled step, stage by stage (kernel.h). */
#include "kernel.h"

static PyMethodDef methods[] = {
    {"posture", k_posture, METH_VARARGS,
     "The normalized posture of every character (engine.sampling, engine.blending)."},
    {"place", k_place, METH_VARARGS, "Root, body frame and girdles in the world (Adaptation._place)."},
    {"legs_before", k_legs_before, METH_VARARGS,
     "The legs by the MKM-quad formula, up to the contacts (Adaptation._legs)."},
    {"legs_after", k_legs_after, METH_VARARGS,
     "The legs after the contacts: girdles, lift, clamp, elbow and phalanx (Adaptation._legs)."},
    {"contacts", k_contacts, METH_VARARGS, "One step of every foot's contact (FootContacts.update)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_mkmquad_engine",
                                    "The engine's compiled step (optional).", -1, methods};

PyMODINIT_FUNC PyInit__mkmquad_engine(void) { return PyModule_Create(&module); }
