/* Stage: not written yet (kernel.h). */
#include "kernel.h"

PyObject *k_place(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    PyErr_SetString(PyExc_NotImplementedError, "k_place: not compiled yet");
    return NULL;
}

PyObject *k_legs_before(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    PyErr_SetString(PyExc_NotImplementedError, "k_legs_before: not compiled yet");
    return NULL;
}

PyObject *k_legs_after(PyObject *self, PyObject *args)
{
    (void)self;
    (void)args;
    PyErr_SetString(PyExc_NotImplementedError, "k_legs_after: not compiled yet");
    return NULL;
}

