/* The engine's compiled step (the optional extension module _mkmquad_engine; docs/engine.md,
 * "The compiled step"): what every stage file shares.
 *
 * Each stage (posture.c, legs.c, contacts.c) is the C twin of one numpy stage of
 * mkmquad_cli/engine (the numpy code stays the reference and the fallback: a test steps both
 * and compares). A stage is one Python-callable function over the whole crowd: it receives a
 * tuple of arrays (the crowd's own state, the bank, its workspace's outputs), loops over the
 * characters, and does for each exactly the arithmetic of the numpy expressions, in their
 * order (compiled with -ffp-contract=off: no fused multiply-adds, so most results are the same
 * bits). Arrays are component-major as in numpy: a (3, 4, C) array's element (i, leg, c) is
 * A[(i * 4 + leg) * C + c] (macros below).
 *
 * Only Python's buffer protocol is used (no numpy C API, no build-time dependency); the GIL is
 * released while the characters are stepped.
 */
#ifndef MKMQUAD_ENGINE_KERNEL_H
#define MKMQUAD_ENGINE_KERNEL_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* A stage's character loop as one function: INLINE forces its helpers into it, CLONES builds
 * it for AVX-512 (x86-64-v4: 8 doubles a vector, 32 registers), AVX2 (floor in one
 * instruction, 4 a vector) and any x86-64, picked at load time (no FMA: -ffp-contract=off; the
 * same operations either way, so the same bits; AVX-512 made the step 1.04-1.06x faster). */
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define INLINE static inline __attribute__((always_inline))
#define CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#else
#define INLINE static inline
#define CLONES
#endif

/* ---- arrays from Python */

#define MAX_VIEWS 96
/* the items of a stage's tuple a Binding can keep */
#define MAX_BOUND 48
#define BINDING_NAME "_mkmquad_engine.binding"

/* Buffers kept from one call of a stage to the next (a capsule from `_mkmquad_engine.binding()`
 * that a caller passes at every call of one stage): numpy exports a buffer in ~0.5 us, and a
 * step passes the same arrays (the crowd's state, constants and workspace) every time, so an
 * item that is the same object as at the last call (of the same kind and access) is not asked
 * again. Holding the export keeps the array from being resized; an array made read-only after
 * it was bound is still written (the engine's arrays never are). */
typedef struct {
    PyObject *obj[MAX_BOUND]; /* owned references, NULL when the slot is empty */
    Py_buffer b[MAX_BOUND];
    char kind[MAX_BOUND], writable[MAX_BOUND];
    int busy; /* a call is using it (another call, from another thread, then binds nothing) */
} Binding;

/* The buffers a stage call holds (released together at its end). */
typedef struct {
    Py_buffer b[MAX_VIEWS]; /* first (views_init) */
    int n;
    const char *stage;
    Binding *bind; /* or NULL */
} Views;

/* A stage call's Views, empty: every field but the buffers zeroed (they are filled one by one;
 * `Views v = {...}` clears all 96 of them, ~8 kB, at every call) */
static inline void views_init(Views *v, const char *stage)
{
    memset((char *)v + sizeof v->b, 0, sizeof *v - sizeof v->b);
    v->stage = stage;
}

/* The largest size (characters, motions, frames) and product of two sizes a stage takes:
 * every item count a stage makes (at most 80 x that) times 8 bytes then fits in Py_ssize_t.
 * Sizes are checked before they are multiplied: C = 2**62 + 1 wraps 12 C to a small count,
 * which a small buffer would match (a segfault, on a direct call). */
#define MAX_ITEMS ((Py_ssize_t)1 << 40)

/* a x b within MAX_ITEMS (b = 1: a alone); 0 with a ValueError naming the stage otherwise */
static inline int sizes_ok(const char *stage, Py_ssize_t a, Py_ssize_t b)
{
    if (a < 0 || b < 0 || (b > 0 && a > MAX_ITEMS / b)) {
        PyErr_Format(PyExc_ValueError, "engine kernel %s: sizes %zd x %zd, negative or over "
                     "%zd items", stage, a, b, MAX_ITEMS);
        return 0;
    }
    return 1;
}

/* A buffer's item type ('d', 'q', '?', ...), its native or little-endian prefix skipped */
static inline char format_of(const Py_buffer *b)
{
    char f = b->format ? b->format[0] : 'B';
    return (f == '<' || f == '=' || f == '@') ? b->format[1] : f;
}

/* Export `o` into b as a C-contiguous array of `items` elements of `kind` ('d' float64, 'q'
 * int64, '?' bool), writable if asked; 0 with a Python error set (b released) otherwise, naming
 * the array: `name` (a named job's field) or its index i. */
static inline int acquire(Views *v, PyObject *o, Py_ssize_t i, const char *name, char kind,
                          Py_ssize_t items, int writable, Py_buffer *b)
{
    char label[64];
#define LABEL() (name != NULL ? PyOS_snprintf(label, sizeof label, "'%s'", name)               \
                              : PyOS_snprintf(label, sizeof label, "array %zd", i), label)
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, b, flags) < 0) {
        PyErr_Format(PyExc_ValueError, "engine kernel %s: %s is not a contiguous%s buffer",
                     v->stage, LABEL(), writable ? " writable" : "");
        return 0;
    }
    char f = format_of(b);
    int ok;
    if (kind == 'd')
        ok = f == 'd' && b->itemsize == 8;
    else if (kind == 'q')
        ok = (f == 'q' || f == 'l') && b->itemsize == 8;
    else
        ok = f == '?' && b->itemsize == 1;
    if (!ok || b->len != items * b->itemsize) {
        PyErr_Format(PyExc_ValueError, "engine kernel %s: %s is %zd bytes of '%s', "
                     "expected %zd items of '%c'", v->stage, LABEL(), b->len,
                     b->format ? b->format : "?", items, kind);
        PyBuffer_Release(b);
        return 0;
    }
#undef LABEL
    return 1;
}

static inline void binding_drop(Binding *B, Py_ssize_t i)
{
    if (B->obj[i] != NULL) {
        PyBuffer_Release(&B->b[i]);
        Py_CLEAR(B->obj[i]);
    }
}

/* The i-th item of the tuple ``arrays`` as a C-contiguous array of ``items`` elements of
 * ``kind`` ('d' float64, 'q' int64, '?' bool), writable if asked; NULL with a Python error set
 * (naming the stage and the item) otherwise. */
static inline void *view_of(Views *v, PyObject *o, Py_ssize_t i, const char *name, char kind,
                            Py_ssize_t items, int writable);

static inline void *view(Views *v, PyObject *arrays, Py_ssize_t i, char kind, Py_ssize_t items,
                  int writable)
{
    if (!sizes_ok(v->stage, items, 1))
        return NULL;
    PyObject *o = PyTuple_GetItem(arrays, i);
    if (o == NULL)
        return NULL;
    return view_of(v, o, i, NULL, kind, items, writable);
}

/* A named job's field: ``fields[key]`` (a dict; ``key`` its interned name, ``name`` the same as
 * text) as `view` takes an item, ``slot`` its place in the binding; NULL with a Python error
 * set (naming the stage and the field) otherwise. */
static inline void *view_named(Views *v, PyObject *fields, PyObject *key, const char *name,
                               Py_ssize_t slot, char kind, Py_ssize_t items, int writable)
{
    PyObject *o = PyDict_GetItemWithError(fields, key);
    if (o == NULL) {
        if (!PyErr_Occurred())
            PyErr_Format(PyExc_ValueError, "engine kernel %s: no field '%s'", v->stage, name);
        return NULL;
    }
    return view_of(v, o, slot, name, kind, items, writable);
}

/* `view` of the object o (item or field i of the call; `name` the field's, or NULL) */
static inline void *view_of(Views *v, PyObject *o, Py_ssize_t i, const char *name, char kind,
                            Py_ssize_t items, int writable)
{
    Binding *B = v->bind;
    if (B != NULL && i < MAX_BOUND) {
        if (B->obj[i] == o && B->kind[i] == kind && B->writable[i] >= writable
            && B->b[i].len == items * B->b[i].itemsize)
            return B->b[i].buf;
        binding_drop(B, i);
        if (!acquire(v, o, i, name, kind, items, writable, &B->b[i]))
            return NULL;
        Py_INCREF(o);
        B->obj[i] = o;
        B->kind[i] = kind;
        B->writable[i] = (char)writable;
        return B->b[i].buf;
    }
    if (v->n >= MAX_VIEWS) {
        PyErr_Format(PyExc_RuntimeError, "engine kernel %s: too many arrays", v->stage);
        return NULL;
    }
    if (!acquire(v, o, i, name, kind, items, writable, &v->b[v->n]))
        return NULL;
    return v->b[v->n++].buf;
}

/* Use the Binding in the capsule `binding` for this call (None: none; a Binding in use by
 * another call: none either); 0 with a Python error set if it is not one. */
static inline int views_bind(Views *v, PyObject *binding)
{
    if (binding == NULL || binding == Py_None)
        return 1;
    Binding *B = PyCapsule_GetPointer(binding, BINDING_NAME);
    if (B == NULL)
        return 0;
    if (!B->busy) {
        B->busy = 1;
        v->bind = B;
    }
    return 1;
}

/* `type *var = view(...)`, or to the caller's `fail:` label (the error set) */
#define VIEW(var, type, v, arrays, i, kind, items, writable)                                 \
    type *var = view(v, arrays, i, kind, items, writable);                                  \
    if (var == NULL)                                                                        \
        goto fail

static inline void views_release(Views *v)
{
    for (int k = 0; k < v->n; k++)
        PyBuffer_Release(&v->b[k]);
    v->n = 0;
    if (v->bind != NULL) { /* its buffers stay for the next call */
        v->bind->busy = 0;
        v->bind = NULL;
    }
}

/* ---- indexing component-major arrays of C characters */

#define AT2(A, i, c, C) (A)[(Py_ssize_t)(i) * (C) + (c)]                            /* (n, C) */
#define AT3(A, i, j, n, c, C) (A)[((Py_ssize_t)(i) * (n) + (j)) * (C) + (c)]         /* (m, n, C) */
#define LEG(A, i, leg, c, C) AT3(A, i, leg, 4, c, C)                              /* (3, 4, C) */

/* ---- the rows a character loop reads and writes, prefetched ahead of it: a character's step
 * in the drive, posture, contacts or pose touches ~45-180 rows (one cache line each per 8
 * characters), too many streams for the hardware's prefetchers, and its arithmetic is long
 * chains that leave few loads in flight (rows past MAX_ROWS are left to the hardware) */

#define MAX_ROWS 192
#define AHEAD 32 /* characters: the next block's */
typedef struct {
    const char *row[MAX_ROWS];
    int n;
    const char *bytes[MAX_ROWS]; /* rows of 1-byte items (a line holds 64 characters) */
    int n_bytes;
} Rows;

static inline void rows_add(Rows *R, const void *base, Py_ssize_t count, Py_ssize_t C, int item)
{
    for (Py_ssize_t i = 0; i < count; i++) {
        const char *row = (const char *)base + i * C * item;
        if (item == 8 && R->n < MAX_ROWS)
            R->row[R->n++] = row;
        else if (item == 1 && R->n_bytes < MAX_ROWS)
            R->bytes[R->n_bytes++] = row;
    }
}

INLINE void rows_prefetch(const Rows *R, Py_ssize_t c, Py_ssize_t C)
{
    Py_ssize_t ahead = c + AHEAD;
#ifdef NO_PREFETCH
    return;
#endif
    if ((c & 7) != 0 || ahead >= C)
        return;
    for (int i = 0; i < R->n; i++)
        __builtin_prefetch(R->row[i] + ahead * 8, 1);
    if ((c & 63) == 0)
        for (int i = 0; i < R->n_bytes; i++)
            __builtin_prefetch(R->bytes[i] + ahead, 1);
}

/* ---- numpy's scalar semantics (its ufuncs, element by element; maximum and minimum are
 * np_maximum, np_minimum below) */

/* np.remainder (Python's modulo: the sign of the divisor; npy_divmod's) */
static inline double np_remainder(double a, double b)
{
    if (a > 0.0 && a < b) /* fmod's result, without its call */
        return a;
    double mod = fmod(a, b);
    if (b == 0.0)
        return mod;
    if (mod != 0.0) {
        if ((b < 0) != (mod < 0))
            mod += b;
    } else {
        mod = copysign(0.0, b);
    }
    return mod;
}

/* np.copyto(int64, float64, casting="unsafe"): truncation; NaN and out of range give
 * INT64_MIN, as x86's conversion does (a plain C cast would be undefined there) */
static inline int64_t np_to_int64(double x)
{
    return (x >= -9223372036854775808.0 && x < 9223372036854775808.0) ? (int64_t)x : INT64_MIN;
}

/* the index np.take(..., mode="clip") reads for i in an axis of n >= 1 */
static inline Py_ssize_t np_clip_index(int64_t i, Py_ssize_t n)
{
    return i < 0 ? 0 : (i >= (int64_t)n ? n - 1 : (Py_ssize_t)i);
}

/* ---- small vector algebra, in numpy's order of operations (encode/leg_geometry.py) */

static inline double inner3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void cross3(const double a[3], const double b[3], double out[3])
{
    for (int i = 0; i < 3; i++) {
        int j = (i + 1) % 3, k = (i + 2) % 3;
        out[i] = a[j] * b[k] - a[k] * b[j];
    }
}

/* v normalized into u (a zero vector stays zero); returns the norm */
static inline double unit3(const double v[3], double u[3])
{
    double n = sqrt(inner3(v, v));
    double d = n > 0.0 ? n : 1.0;
    for (int i = 0; i < 3; i++)
        u[i] = v[i] / d;
    return n;
}

/* numpy's maximum(a, b) and minimum(a, b): a NaN in either gives NaN, ties give a */
static inline double np_maximum(double a, double b)
{
    return (a >= b || a != a) ? a : b;
}

static inline double np_minimum(double a, double b)
{
    return (a <= b || a != a) ? a : b;
}

/* character c's rotation of a component-major (3, 3, C) array R as row-major r[i*3+j] */
static inline void frame_at(const double *R, Py_ssize_t c, Py_ssize_t C, double r[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[i * 3 + j] = AT3(R, i, j, 3, c, C);
}

/* the length of the i-th item of a tuple (its first axis), -1 with a Python error set */
static inline Py_ssize_t length_of(PyObject *arrays, Py_ssize_t i)
{
    PyObject *o = PyTuple_GetItem(arrays, i);
    return o == NULL ? -1 : PyObject_Length(o);
}

/* out = r · v for a row-major 3×3 rotation r (r[i*3+j]); out must not be v */
static inline void rotate3(const double r[9], const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = r[i * 3 + 0] * v[0] + r[i * 3 + 1] * v[1] + r[i * 3 + 2] * v[2];
}

/* ---- terrain (engine/terrain.py): the same arithmetic as Flat, Slope and HeightMap */

typedef struct {
    int kind;              /* 0 flat, 1 slope, 2 height map */
    double height;         /* the base height (every kind) */
    double cos_a, sin_a;   /* slope: np.cos/np.sin of its direction (from Python) */
    double tan_s;          /* slope: np.tan of its angle */
    double cell;           /* height map: its cell size */
    const double *map;     /* height map: rows × cols, row-major */
    Py_ssize_t rows, cols;
} Terrain;

/* A terrain from Python's ``(kind, (height, cos_a, sin_a, tan_s, cell), map)`` (map a 2-D
 * float64 array for a height map, else ignored; `engine.kernel.terrain_spec` makes it). */
static inline int terrain_of(Views *v, PyObject *spec, Terrain *T)
{
    memset(T, 0, sizeof *T);
    PyObject *map = NULL;
    if (!PyArg_ParseTuple(spec, "i(ddddd)O", &T->kind, &T->height, &T->cos_a, &T->sin_a,
                          &T->tan_s, &T->cell, &map))
        return 0;
    if (T->kind != 2)
        return 1;
    if (v->n >= MAX_VIEWS) {
        PyErr_Format(PyExc_RuntimeError, "engine kernel %s: too many arrays", v->stage);
        return 0;
    }
    Py_buffer *b = &v->b[v->n];
    if (PyObject_GetBuffer(map, b, PyBUF_ND | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return 0;
    v->n++;
    if (b->ndim != 2 || format_of(b) != 'd' || b->itemsize != 8 || b->shape[0] < 2
        || b->shape[1] < 2) {
        PyErr_Format(PyExc_ValueError, "engine kernel %s: the height map must be a 2-D float64 "
                     "array of at least 2x2", v->stage);
        return 0;
    }
    T->map = b->buf;
    T->rows = b->shape[0];
    T->cols = b->shape[1];
    return 1;
}

/* numpy's clip(x, lo, hi) (NaN stays NaN) */
static inline double clip(double x, double lo, double hi)
{
    return x < lo ? lo : (x > hi ? hi : x);
}

/* fmin(a, b) for a b that is never NaN, inline (glibc's fmin is a call: 24 per character in
 * place): minsd's choice, b where a is NaN or equal to it */
static inline double min_of(double a, double b)
{
    return a < b ? a : b;
}

static inline double terrain_at(const Terrain *T, double x, double z)
{
    if (T->kind == 0)
        return T->height;
    if (T->kind == 1) {
        double out = x * T->cos_a;
        out -= z * T->sin_a;
        out *= T->tan_s;
        return out + T->height;
    }
    Py_ssize_t rows = T->rows, cols = T->cols;
    double fu = clip(x / T->cell, 0.0, (double)cols - 1.0);
    double c0 = min_of(floor(fu), (double)(cols - 2));
    fu -= c0;
    double fv = clip(z / T->cell, 0.0, (double)rows - 1.0);
    double r0 = min_of(floor(fv), (double)(rows - 2));
    fv -= r0;
    double index = r0 * (double)cols + c0;
    /* numpy casts a NaN index to INT64_MIN and `take(mode="clip")` clips it to 0 */
    Py_ssize_t k = index == index ? (Py_ssize_t)index : 0;
    const double *h = T->map;
    Py_ssize_t last = rows * cols - 1;
#define TAKE(i) h[(i) < 0 ? 0 : ((i) > last ? last : (i))]
    double top = TAKE(k) * (1.0 - fu);
    top += TAKE(k + 1) * fu;
    double bottom = TAKE(k + cols) * (1.0 - fu);
    bottom += TAKE(k + cols + 1) * fu;
#undef TAKE
    double out = top * (1.0 - fv);
    out += T->height;
    out += bottom * fv;
    return out;
}

/* ---- the stages (one per file; module.c lists them) */

PyObject *k_posture(PyObject *self, PyObject *args);     /* posture.c */
PyObject *k_place(PyObject *self, PyObject *args);       /* legs.c */
PyObject *k_legs_before(PyObject *self, PyObject *args); /* legs.c */
PyObject *k_legs_after(PyObject *self, PyObject *args);  /* legs.c */
PyObject *k_contacts(PyObject *self, PyObject *args);    /* contacts.c */
PyObject *k_quality(PyObject *self, PyObject *args);     /* quality.c (the metrics) */
PyObject *k_pose(PyObject *self, PyObject *args);        /* pose.c */
PyObject *k_drive_before(PyObject *self, PyObject *args); /* drive.c (the speed control) */
PyObject *k_drive_after(PyObject *self, PyObject *args);  /* drive.c */
PyObject *k_elementary(PyObject *self, PyObject *args);   /* drive.c (its log and exp) */

/* drive_after fused into the posture's pass (drive.c; posture.c runs it tile by tile):
 * drive_after_with binds drive_after's arrays (0 with a Python error set) and calls `pass`
 * with them, which runs drive_after_run over characters [c0, c0 + n) once the posture has
 * written them and drive_after_prefetch ahead of character c */
typedef struct DriveAfter DriveAfter;
int drive_after_with(PyObject *arrays, PyObject *binding, Py_ssize_t C,
                     void (*pass)(DriveAfter *, void *), void *context);
void drive_after_run(DriveAfter *D, Py_ssize_t c0, Py_ssize_t n, double t, double dt);
void drive_after_prefetch(const DriveAfter *D, Py_ssize_t c);

#endif
