/* Stage: not written yet (kernel.h). */
#include "kernel.h"

PyObject *k_contacts(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    PyErr_SetString(PyExc_NotImplementedError, "k_contacts: not compiled yet");
    return NULL;
}

