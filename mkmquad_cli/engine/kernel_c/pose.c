/* The runtime pose in local joint rotations (engine/pose.py's JointRotations.update, the
 * reference): per character, the root's local rotation and every leg joint's, as unit
 * quaternions (x, y, z, w) in the hemisphere of the last step's. The same arithmetic as
 * numpy's, operation for operation (kernel.h), laid out as numpy lays it: for a block of NB
 * characters, every operation is one loop over the block's characters, which the compiler
 * turns into vector instructions (one character at a time, the square roots and divisions,
 * ~20 cycles each, held the stage at 0.8 us per character). */
#include "kernel.h"

enum {
    Q_BODY, Q_SHOULDER, Q_ELBOW, Q_WRIST, Q_PHALANX, Q_EXTREMITY, Q_INDEX, Q_ROOT, Q_GIRDLE,
    Q_REST, Q_RIGID, Q_ROTATIONS, Q_N
};

#define SLOTS 17
#define NB 32 /* characters per block: the block's arrays (~20 kB) stay in L1 */
#define EACH for (int c = 0; c < n; c++)

typedef double blk[NB];

/* out = a ⊗ b (a* ⊗ b when conjugate_a) over the block (pose.product: its terms, in its
 * order, per component; a conjugate's x, y, z negated on load, exactly, as its terms' signs
 * flip there), one loop over the block for all four components (their sums in registers) */
INLINE void product(int n, const blk a[4], const blk b[4], int conjugate_a, blk out[4])
{
    const double s = conjugate_a ? -1.0 : 1.0;
    const double *restrict a0 = a[0], *restrict a1 = a[1], *restrict a2 = a[2];
    const double *restrict a3 = a[3], *restrict b0 = b[0], *restrict b1 = b[1];
    const double *restrict b2 = b[2], *restrict b3 = b[3];
    double *restrict o0 = out[0], *restrict o1 = out[1], *restrict o2 = out[2];
    double *restrict o3 = out[3];
    EACH {
        const double ax = a0[c] * s, ay = a1[c] * s, az = a2[c] * s, aw = a3[c];
        double x = aw * b0[c];
        x += ax * b3[c];
        x += ay * b2[c];
        x -= az * b1[c];
        double y = aw * b1[c];
        y -= ax * b2[c];
        y += ay * b3[c];
        y += az * b0[c];
        double z = aw * b2[c];
        z += ax * b1[c];
        z -= ay * b0[c];
        z += az * b3[c];
        double w = aw * b3[c];
        w -= ax * b0[c];
        w -= ay * b1[c];
        w -= az * b2[c];
        o0[c] = x, o1[c] = y, o2[c] = z, o3[c] = w;
    }
}

/* the quaternions of rotations m[r][col] over the block into q (pose.shepperd): every case
 * computed, the case chosen character by character */
INLINE void shepperd(int n, const double *const m[3][3], blk q[4])
{
    EACH {
        const double m00 = m[0][0][c], m11 = m[1][1][c], m22 = m[2][2][c];
        double t = m00 + m11;
        t += m22;
        /* the cases as 0/1 (doubles: the selects below stay vector blends) */
        double a = t > 0.0 ? 1.0 : 0.0;
        double b = m00 > m11 ? 1.0 : 0.0;
        b = m00 > m22 ? b : 0.0;
        b = a != 0.0 ? 0.0 : b;
        double d = m11 > m22 ? 1.0 : 0.0;
        d = a + b != 0.0 ? 0.0 : d;
        double r1 = m00 + 1.0;
        r1 -= m11;
        r1 -= m22;
        double r2 = m11 + 1.0;
        r2 -= m00;
        r2 -= m22;
        double r3 = m22 + 1.0;
        r3 -= m00;
        r3 -= m11;
        double rad = d != 0.0 ? r2 : r3;
        rad = b != 0.0 ? r1 : rad;
        rad = a != 0.0 ? t + 1.0 : rad;
        /* numpy's floor for its unused cases (np.maximum: a NaN stays; the chosen radicand
         * is at least 1) */
        const double sc = sqrt(!(rad < 0.25) ? rad : 0.25) * 2.0;
        double inv = 1.0 / sc;
        double bg = sc * 0.25;
        double d21 = (m[2][1][c] - m[1][2][c]) * inv, d02 = (m[0][2][c] - m[2][0][c]) * inv;
        double d10 = (m[1][0][c] - m[0][1][c]) * inv, s01 = (m[0][1][c] + m[1][0][c]) * inv;
        double s02 = (m[0][2][c] + m[2][0][c]) * inv, s12 = (m[1][2][c] + m[2][1][c]) * inv;
        double x = d != 0.0 ? s01 : s02, y = d != 0.0 ? bg : s12;
        double z = d != 0.0 ? s12 : bg, w = d != 0.0 ? d02 : d10;
        x = b != 0.0 ? bg : x;
        y = b != 0.0 ? s01 : y;
        z = b != 0.0 ? s02 : z;
        w = b != 0.0 ? d21 : w;
        q[0][c] = a != 0.0 ? d21 : x;
        q[1][c] = a != 0.0 ? d02 : y;
        q[2][c] = a != 0.0 ? d10 : z;
        q[3][c] = a != 0.0 ? bg : w;
    }
}

/* the bone a = bodyᵀ (p1 − p0) of the block's characters in the body frame and its unit
 * e1 = a / where(|a| > 0, |a|, 1) (pose.update, pose.bone_frames), one loop */
INLINE void bone_unit(int n, const double *const p1[3], const double *const p0[3],
                      const double *const b[3][3], blk e[3])
{
    EACH {
        const double d0 = p1[0][c] - p0[0][c], d1 = p1[1][c] - p0[1][c];
        const double d2 = p1[2][c] - p0[2][c];
        double a[3];
        for (int k = 0; k < 3; k++) {
            double o = d0 * b[0][k][c];
            o += d1 * b[1][k][c];
            o += d2 * b[2][k][c];
            a[k] = o;
        }
        double q = a[0] * a[0];
        q += a[1] * a[1];
        q += a[2] * a[2];
        const double m = sqrt(q);
        const double inv = 1.0 / (m > 0.0 ? m : 1.0);
        e[0][c] = a[0] * inv;
        e[1][c] = a[1] * inv;
        e[2][c] = a[2] * inv;
    }
}

/* e2 (the hint h made perpendicular to e1, unit) and e3 = e1 × e2 (pose.bone_frames) */
INLINE void twist_axes(int n, const blk e1[3], const blk h[3], double weak, blk e2[3],
                       blk e3[3])
{
    blk m;
    EACH {
        double along = h[0][c] * e1[0][c];
        along += h[1][c] * e1[1][c];
        along += h[2][c] * e1[2][c];
        e2[0][c] = h[0][c] - e1[0][c] * along;
        e2[1][c] = h[1][c] - e1[1][c] * along;
        e2[2][c] = h[2][c] - e1[2][c] * along;
        double s = e2[0][c] * e2[0][c];
        s += e2[1][c] * e2[1][c];
        s += e2[2][c] * e2[2][c];
        m[c] = sqrt(s);
    }
    double least = INFINITY;
    EACH least = m[c] < least ? m[c] : least;
    if (least <= weak) /* the body's forward axis instead: f − e1_x · e1 */
        for (int c = 0; c < n; c++) {
            if (!(m[c] <= weak))
                continue;
            e2[0][c] = 1.0 - e1[0][c] * e1[0][c];
            e2[1][c] = 0.0 - e1[0][c] * e1[1][c];
            e2[2][c] = 0.0 - e1[0][c] * e1[2][c];
            double s = e2[0][c] * e2[0][c];
            s += e2[1][c] * e2[1][c];
            s += e2[2][c] * e2[2][c];
            m[c] = sqrt(s);
        }
    EACH {
        double inv = 1.0 / (m[c] == 0.0 ? 1.0 : m[c]);
        e2[0][c] *= inv;
        e2[1][c] *= inv;
        e2[2][c] *= inv;
        e3[0][c] = e1[1][c] * e2[2][c] - e1[2][c] * e2[1][c];
        e3[1][c] = e1[2][c] * e2[0][c] - e1[0][c] * e2[2][c];
        e3[2][c] = e1[0][c] * e2[1][c] - e1[1][c] * e2[0][c];
    }
}

/* the block's quaternions into slot `s` of rotations (4, SLOTS, C) from character c0, each
 * in the hemisphere of what it held (pose.hemisphere) */
INLINE void store(int n, double *rot, const blk q[4], int s, Py_ssize_t c0, Py_ssize_t C)
{
    double *restrict p[4];
    for (int i = 0; i < 4; i++)
        p[i] = rot + ((Py_ssize_t)i * SLOTS + s) * C + c0;
    EACH {
        double dot = q[0][c] * p[0][c];
        dot += q[1][c] * p[1][c];
        dot += q[2][c] * p[2][c];
        dot += q[3][c] * p[3][c];
        int flip = dot < 0.0;
        p[0][c] = flip ? -q[0][c] : q[0][c];
        p[1][c] = flip ? -q[1][c] : q[1][c];
        p[2][c] = flip ? -q[2][c] : q[2][c];
        p[3][c] = flip ? -q[3][c] : q[3][c];
    }
}

/* a rig constant (4, inner, R) at `off`, for each character's rig r[c] */
INLINE void rig_at(int n, const double *A, Py_ssize_t off, Py_ssize_t inner,
                   const int64_t *r, Py_ssize_t R, blk q[4])
{
    for (int i = 0; i < 4; i++) {
        const double *row = A + ((Py_ssize_t)i * inner + off) * R;
        EACH q[i][c] = row[r[c]];
    }
}

/* One leg of a block of characters (c0 .. c0 + n): its four joints' local rotations. */
INLINE void leg_block(int n, const double *const points[5], const double *const b[3][3],
                      int leg, Py_ssize_t c0, Py_ssize_t C, const int64_t *r, Py_ssize_t R,
                      const double *girdle, const double *rest, const char *rigid,
                      double kappa2, double weak, double *rot)
{
    blk e[4][3][3]; /* e[joint][column][component] */
    for (int j = 0; j < 4; j++) { /* the bone in the body frame: bodyᵀ (child − joint) */
        const double *p1[3], *p0[3];
        for (int i = 0; i < 3; i++) {
            p1[i] = points[j + 1] + ((Py_ssize_t)i * 4 + leg) * C + c0;
            p0[i] = points[j] + ((Py_ssize_t)i * 4 + leg) * C + c0;
        }
        bone_unit(n, p1, p0, b, e[j][0]);
    }
    blk q_w[4][4];
    for (int j0 = 0; j0 < 4; j0 += 2) { /* the hint n (n · r) + kappa2 r of each plane */
        blk nv[3], h[3];
        const blk *u = e[j0][0], *v = e[j0 + 1][0];
        EACH {
            nv[0][c] = u[1][c] * v[2][c] - u[2][c] * v[1][c];
            nv[1][c] = u[2][c] * v[0][c] - u[0][c] * v[2][c];
            nv[2][c] = u[0][c] * v[1][c] - u[1][c] * v[0][c];
            h[0][c] = nv[0][c] * nv[2][c];
            h[1][c] = nv[1][c] * nv[2][c];
            h[2][c] = nv[2][c] * nv[2][c];
            h[2][c] += kappa2;
        }
        for (int j = j0; j < j0 + 2; j++) {
            blk q_e[4], q_l[4];
            twist_axes(n, e[j][0], h, weak, e[j][1], e[j][2]);
            const double *const m[3][3] = {{e[j][0][0], e[j][1][0], e[j][2][0]},
                                           {e[j][0][1], e[j][1][1], e[j][2][1]},
                                           {e[j][0][2], e[j][1][2], e[j][2][2]}};
            shepperd(n, m, q_e);
            rig_at(n, rest, leg * 4 + j, 16, r, R, q_l);
            product(n, q_e, q_l, 0, q_w[j]); /* W = E Lᵀ */
        }
    }
    blk local[4], g[4];
    rig_at(n, girdle, leg, 4, r, R, g);
    product(n, g, q_w[0], 0, local);
    store(n, rot, local, 1 + 4 * leg, c0, C);
    blk no_phalanx;
    EACH no_phalanx[c] = rigid[leg * R + r[c]] ? 1.0 : 0.0;
    for (int j = 1; j < 4; j++) { /* W_{j-1}ᵀ W_j */
        product(n, q_w[j - 1], q_w[j], 1, local);
        if (j == 3)
            for (int i = 0; i < 4; i++) /* no phalanx joint: the identity */
                EACH local[i][c] = no_phalanx[c] != 0.0 ? (i == 3 ? 1.0 : 0.0) : local[i][c];
        store(n, rot, local, 1 + 4 * leg + j, c0, C);
    }
}

/* pose((body, shoulder, elbow, wrist, phalanx, extremity, index, rig root, rig girdle,
 *       rig rest, rig rigid, rotations), kappa2, weak, R[, binding]): JointRotations.update
 *       (rotations (4, SLOTS, C) in place; R skeletons in the rig) */
/* the rows of C characters the pose reads and writes: at 10,000 characters ~140 rows
 * stream from memory, too many streams for the hardware's prefetchers (kernel.h's Rows) */
static void pose_rows(Rows *rows, Py_ssize_t C, const double *body,
                      const double *const points[5], const int64_t *index, const double *rot)
{
    rows_add(rows, body, 9, C, 8);
    for (int j = 0; j < 5; j++)
        rows_add(rows, points[j], 12, C, 8);
    rows_add(rows, index, 1, C, 8);
    rows_add(rows, rot, 4 * SLOTS, C, 8);
}

CLONES PyObject *k_pose(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *binding = NULL;
    double kappa2, weak;
    Py_ssize_t R;
    if (!PyArg_ParseTuple(args, "O!ddn|O", &PyTuple_Type, &arrays, &kappa2, &weak, &R,
                          &binding))
        return NULL;
    if (PyTuple_GET_SIZE(arrays) != Q_N)
        return PyErr_Format(PyExc_ValueError, "engine kernel pose: %d arrays expected", Q_N);
    if (R < 1)
        return PyErr_Format(PyExc_ValueError, "engine kernel pose: %zd skeletons", R);
    Views v;
    views_init(&v, "pose");
    Py_ssize_t C = length_of(arrays, Q_INDEX);
    if (C < 0 || !sizes_ok("pose", C, 1) || !sizes_ok("pose", R, 1)
        || !views_bind(&v, binding))
        goto fail;
    VIEW(body, const double, &v, arrays, Q_BODY, 'd', 9 * C, 0);
    VIEW(shoulder, const double, &v, arrays, Q_SHOULDER, 'd', 12 * C, 0);
    VIEW(elbow, const double, &v, arrays, Q_ELBOW, 'd', 12 * C, 0);
    VIEW(wrist, const double, &v, arrays, Q_WRIST, 'd', 12 * C, 0);
    VIEW(phalanx, const double, &v, arrays, Q_PHALANX, 'd', 12 * C, 0);
    VIEW(extremity, const double, &v, arrays, Q_EXTREMITY, 'd', 12 * C, 0);
    VIEW(index, const int64_t, &v, arrays, Q_INDEX, 'q', C, 0);
    VIEW(root_q, const double, &v, arrays, Q_ROOT, 'd', 4 * R, 0);
    VIEW(girdle, const double, &v, arrays, Q_GIRDLE, 'd', 16 * R, 0);
    VIEW(rest, const double, &v, arrays, Q_REST, 'd', 64 * R, 0);
    VIEW(rigid, const char, &v, arrays, Q_RIGID, '?', 4 * R, 0);
    VIEW(rot, double, &v, arrays, Q_ROTATIONS, 'd', 4 * SLOTS * C, 1);
    for (Py_ssize_t c = 0; c < C; c++)
        if (index[c] < 0 || index[c] >= R) {
            PyErr_Format(PyExc_ValueError, "engine kernel pose: character %zd's rig index %lld "
                         "is not in 0..%zd", c, (long long)index[c], R - 1);
            goto fail;
        }
    Py_BEGIN_ALLOW_THREADS
    const double *const points[5] = {shoulder, elbow, wrist, phalanx, extremity};
    Rows rows = {0}; /* the next block's lines of them, a quarter before each leg */
    pose_rows(&rows, C, body, points, index, rot);
    for (Py_ssize_t c0 = 0; c0 < C; c0 += NB) {
        const int n = (int)(C - c0 < NB ? C - c0 : NB);
        const int64_t *r = index + c0;
        const double *b[3][3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                b[i][j] = body + ((Py_ssize_t)i * 3 + j) * C + c0;
        for (int leg = 0; leg < 4; leg++) {
            rows_prefetch(&rows, c0 + leg * (NB / 4), C);
            leg_block(n, points, (const double *const(*)[3])b, leg, c0, C, r, R, girdle, rest,
                      rigid, kappa2, weak, rot);
        }
        blk q_b[4], q_k[4], local[4];
        shepperd(n, (const double *const(*)[3])b, q_b);
        rig_at(n, root_q, 0, 1, r, R, q_k);
        product(n, q_b, q_k, 0, local);
        store(n, rot, local, 0, c0, C);
    }
    Py_END_ALLOW_THREADS
    views_release(&v);
    Py_RETURN_NONE;
fail:
    views_release(&v);
    return NULL;
}
