/* Forward kinematics of BVH channels, one pass per frame: the compiled kernel of
 * mkmquad_cli/core/kinematics.py (built as the optional extension module _mkmquad_fk; when it is
 * missing the numpy path runs instead, with the same results to ~1e-13).
 *
 * BVH semantics as in kinematics.py: a point's local transform is a translation (its OFFSET, any
 * position channel replacing that component) followed by its rotation channels composed
 * intrinsically in file order; each elementary rotation right-multiplies the parent's world
 * matrix, mixing two of its columns. Sines and cosines of degrees: exact reduction to a quarter
 * turn (r = θ - 90 q), then fdlibm's minimax polynomials on [-π/4, π/4] (error < 1 ulp there).
 *
 * Only Python's buffer protocol is used (no numpy C API, no build-time dependency); the GIL is
 * released while it runs.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* Sines and cosines of n angles in degrees, branch-free so that the compiler vectorizes it (an
 * AVX2+FMA clone is built beside the baseline one and picked at run time). |deg| >= 1e9 is left
 * to libm afterwards (never on real data). */
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
__attribute__((target_clones("avx2,fma", "default")))
#endif
static void sincos_deg(const double *deg, double *s, double *c, Py_ssize_t n)
{
    const double M = 6755399441055744.0; /* 1.5 * 2^52: (v + M) - M rounds v to an integer */
    for (Py_ssize_t k = 0; k < n; k++) {
        double d = deg[k];
        double q = (d * (1.0 / 90.0) + M) - M;     /* the nearest quarter turn */
        double quad = q - 4.0 * ((q * 0.25 - 0.375 + M) - M); /* q mod 4, in 0..3 */
        double r = d - 90.0 * q;                   /* |r| <= 45, exact */
        double x = r * (M_PI / 180.0);
        double z = x * x;
        double sp = x + x * z * (-1.66666666666666324348e-01 + z * (8.33333333332248946124e-03
                   + z * (-1.98412698298579493134e-04 + z * (2.75573137070700676789e-06
                   + z * (-2.50507602534068634195e-08 + z * 1.58969099521155010221e-10)))));
        double cp = 1.0 - 0.5 * z + z * z * (4.16666666666666019037e-02
                   + z * (-1.38888888888741095749e-03 + z * (2.48015872894767294178e-05
                   + z * (-2.75573143513906633035e-07 + z * (2.08757232129817482790e-09
                   + z * -1.13596475577881948265e-11)))));
        /* cos and sin of the quarter turns, exactly 0 or ±1 (cubics through the four points),
         * so the sums below are the right one of ±sp, ±cp exactly: no branch */
        double cq = (quad - 1.0) * (quad - 3.0) * (quad + 1.0) * (1.0 / 3.0);
        double sq = (quad - 2.0) * (quad - 4.0) * quad * (1.0 / 3.0);
        s[k] = sp * cq + cp * sq;
        c[k] = cp * cq - sp * sq;
    }
    for (Py_ssize_t k = 0; k < n; k++)
        if (!(fabs(deg[k]) < 1e9)) {
            double x = fmod(deg[k], 360.0) * (M_PI / 180.0);
            s[k] = sin(x);
            c[k] = cos(x);
        }
}

static int need(Py_buffer *b, Py_ssize_t items, const char *what)
{
    if (b->len != items * 8) {
        PyErr_Format(PyExc_ValueError, "fk: %s has %zd bytes, expected %zd", what, b->len,
                     items * 8);
        return 0;
    }
    return 1;
}

#define BLOCK 256 /* frames per block: the block's matrices stay in the L2 cache */

#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define CLONES __attribute__((target_clones("avx2", "default")))
#else
#define CLONES
#endif

/* p = q + Q t and R = Q over a block of n frames (structure of arrays: each of the 9 matrix
 * entries and 3 coordinates of a point is a row of BLOCK frames). t: 3 rows, or constants. */
CLONES static void translate(Py_ssize_t n, double *restrict R, double *restrict p,
                             const double *restrict Q, const double *restrict q,
                             const double *t0, const double *t1, const double *t2,
                             const double *tc)
{
    for (int r = 0; r < 3; r++) {
        const double *restrict Q0 = Q + (3 * r) * BLOCK, *restrict Q1 = Q0 + BLOCK,
                     *restrict Q2 = Q1 + BLOCK, *restrict qr = q + r * BLOCK;
        double *restrict pr = p + r * BLOCK;
        for (Py_ssize_t f = 0; f < n; f++) {
            double x = t0 ? t0[f] : tc[0], y = t1 ? t1[f] : tc[1], z = t2 ? t2[f] : tc[2];
            pr[f] = qr[f] + Q0[f] * x + Q1[f] * y + Q2[f] * z;
        }
    }
    if (R) memcpy(R, Q, sizeof(double) * 9 * BLOCK);
}

/* R = R * Rot_axis(θ) over a block: mixes columns ci and cj of every row. */
CLONES static void rotate(Py_ssize_t n, double *restrict R, int ci, int cj,
                          const double *restrict s, const double *restrict c)
{
    for (int r = 0; r < 3; r++) {
        double *restrict A = R + (3 * r + ci) * BLOCK, *restrict B = R + (3 * r + cj) * BLOCK;
        for (Py_ssize_t f = 0; f < n; f++) {
            double a = A[f], b = B[f];
            A[f] = a * c[f] + b * s[f];
            B[f] = b * c[f] - a * s[f];
        }
    }
}

static PyObject *fk(PyObject *self, PyObject *args)
{
    (void)self;
    Py_ssize_t F, C, P, W;
    Py_buffer vb, ob, pb, rab, rcb, pcb, sb, outp, outr;
    if (!PyArg_ParseTuple(args, "nnnny*y*y*y*y*y*y*w*w*", &F, &C, &P, &W, &vb, &ob, &pb, &rab,
                          &rcb, &pcb, &sb, &outp, &outr))
        return NULL;
    PyObject *result = NULL;
    double *work = NULL;
    if (!(need(&vb, F * C, "values") && need(&ob, P * 3, "offsets") && need(&pb, P, "parents")
          && need(&rab, P * 3, "rotation axes") && need(&rcb, P * 3, "rotation columns")
          && need(&pcb, P * 3, "position columns") && need(&sb, P, "slots")
          && need(&outp, F * P * 3, "positions") && need(&outr, F * W * 9, "rotations")))
        goto done;
    const double *values = vb.buf, *offsets = ob.buf;
    const int64_t *parents = pb.buf, *rot_axis = rab.buf, *rot_col = rcb.buf,
                  *pos_col = pcb.buf, *slot = sb.buf;
    for (Py_ssize_t i = 0; i < P; i++) { /* indices are trusted only after this check */
        if (parents[i] >= i || (i == 0) != (parents[i] < 0) || slot[i] >= W || slot[i] < -1) {
            PyErr_SetString(PyExc_ValueError, "fk: points not in topological order");
            goto done;
        }
        for (int k = 0; k < 3; k++)
            if (rot_axis[3 * i + k] > 2 || pos_col[3 * i + k] >= C || pos_col[3 * i + k] < -1
                || (rot_axis[3 * i + k] >= 0
                    && (rot_col[3 * i + k] < 0 || rot_col[3 * i + k] >= C))) {
                PyErr_SetString(PyExc_ValueError, "fk: a channel index is out of range");
                goto done;
            }
    }
    /* Which points are parents (their matrices are needed), and the channel columns read. */
    Py_ssize_t n_ang = 0, n_pos = 0;
    for (Py_ssize_t i = 0; i < 3 * P; i++) {
        n_ang += rot_axis[i] >= 0;
        n_pos += pos_col[i] >= 0;
    }
    size_t per_block = (size_t)P * 12 + 3 * (size_t)n_ang + (size_t)n_pos + 12;
    work = PyMem_Malloc(sizeof(double) * BLOCK * per_block + (size_t)P
                        + sizeof(Py_ssize_t) * (size_t)(n_ang + n_pos + 2));
    if (!work) { PyErr_NoMemory(); goto done; }
    double *Rw = work, *Pw = Rw + (size_t)P * 9 * BLOCK, *ang = Pw + (size_t)P * 3 * BLOCK;
    double *sn = ang + (size_t)n_ang * BLOCK, *cs = sn + (size_t)n_ang * BLOCK;
    double *tr = cs + (size_t)n_ang * BLOCK, *ident = tr + (size_t)n_pos * BLOCK;
    char *is_parent = (char *)(ident + 12 * BLOCK);
    memset(is_parent, 0, (size_t)P);
    /* the columns read, in the order the angle and translation rows hold them */
    Py_ssize_t *ang_col = (Py_ssize_t *)(((uintptr_t)(is_parent + P) + 7) & ~(uintptr_t)7);
    Py_ssize_t *tr_col = ang_col + n_ang;
    for (Py_ssize_t i = 0, a = 0, t = 0; i < 3 * P; i++) {
        if (rot_axis[i] >= 0) ang_col[a++] = (Py_ssize_t)rot_col[i];
        if (pos_col[i] >= 0) tr_col[t++] = (Py_ssize_t)pos_col[i];
    }
    for (Py_ssize_t i = 1; i < P; i++) is_parent[parents[i]] = 1;
    for (int e = 0; e < 12 * BLOCK; e++) ident[e] = 0.0;
    for (int f = 0; f < BLOCK; f++) ident[0 * BLOCK + f] = ident[4 * BLOCK + f] = ident[8 * BLOCK + f] = 1.0;
    double *pos = outp.buf, *rot = outr.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t f0 = 0; f0 < F; f0 += BLOCK) {
        Py_ssize_t n = F - f0 < BLOCK ? F - f0 : BLOCK;
        /* gather the block's angles and translations, frame-major -> channel rows */
        const double *blk = values + f0 * C;
        for (Py_ssize_t a = 0; a < n_ang; a++) {
            const double *src = blk + ang_col[a];
            double *dst = ang + a * BLOCK;
            for (Py_ssize_t f = 0; f < n; f++) dst[f] = src[f * C];
        }
        for (Py_ssize_t a = 0; a < n_pos; a++) {
            const double *src = blk + tr_col[a];
            double *dst = tr + a * BLOCK;
            for (Py_ssize_t f = 0; f < n; f++) dst[f] = src[f * C];
        }
        for (Py_ssize_t a = 0; a < n_ang; a++)
            sincos_deg(ang + a * BLOCK, sn + a * BLOCK, cs + a * BLOCK, n);
        Py_ssize_t a = 0, t = 0;
        for (Py_ssize_t i = 0; i < P; i++) {
            const double *tt[3];
            for (int k = 0; k < 3; k++) tt[k] = pos_col[3 * i + k] >= 0 ? tr + (t++) * BLOCK : NULL;
            int keep = is_parent[i] || slot[i] >= 0;
            double *R = Rw + (size_t)i * 9 * BLOCK;
            if (parents[i] < 0)
                translate(n, keep ? R : NULL, Pw, ident, ident + 9 * BLOCK, tt[0], tt[1], tt[2],
                          offsets + 3 * i);
            else
                translate(n, keep ? R : NULL, Pw + (size_t)i * 3 * BLOCK,
                          Rw + (size_t)parents[i] * 9 * BLOCK, Pw + (size_t)parents[i] * 3 * BLOCK,
                          tt[0], tt[1], tt[2], offsets + 3 * i);
            for (int k = 0; k < 3 && rot_axis[3 * i + k] >= 0; k++, a++) {
                if (!keep) continue;
                int axis = (int)rot_axis[3 * i + k];
                rotate(n, R, (axis + 1) % 3, (axis + 2) % 3, sn + a * BLOCK, cs + a * BLOCK);
            }
        }
        /* scatter back to frame-major outputs: written in order, read across the rows */
        for (Py_ssize_t f = 0; f < n; f++) {
            double *dst = pos + (f0 + f) * P * 3;
            const double *src = Pw + f;
            for (Py_ssize_t j = 0; j < 3 * P; j++) dst[j] = src[j * BLOCK];
        }
        for (Py_ssize_t i = 0; i < P; i++) {
            if (slot[i] < 0) continue;
            for (Py_ssize_t f = 0; f < n; f++) {
                double *out = rot + ((f0 + f) * W + slot[i]) * 9;
                for (int e = 0; e < 9; e++) out[e] = Rw[((size_t)i * 9 + e) * BLOCK + f];
            }
        }
    }
    Py_END_ALLOW_THREADS
    result = Py_None;
    Py_INCREF(result);
done:
    PyMem_Free(work);
    PyBuffer_Release(&vb); PyBuffer_Release(&ob); PyBuffer_Release(&pb);
    PyBuffer_Release(&rab); PyBuffer_Release(&rcb); PyBuffer_Release(&pcb);
    PyBuffer_Release(&sb); PyBuffer_Release(&outp); PyBuffer_Release(&outr);
    return result;
}

static PyMethodDef methods[] = {
    {"fk", fk, METH_VARARGS,
     "fk(frames, channels, points, wanted, values, offsets, parents, rot_axes, rot_cols, "
     "pos_cols, slots, out_positions, out_rotations): forward kinematics into the outputs."},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_mkmquad_fk",
                                    "Compiled forward kinematics of mkmquad.", -1, methods};

PyMODINIT_FUNC PyInit__mkmquad_fk(void) { return PyModule_Create(&module); }
