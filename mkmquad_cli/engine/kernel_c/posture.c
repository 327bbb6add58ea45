/* Stage: not written yet (kernel.h). */
#include "kernel.h"

PyObject *k_posture(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    PyErr_SetString(PyExc_NotImplementedError, "k_posture: not compiled yet");
    return NULL;
}

