/* Stages: the body placed over the terrain and the legs (engine/adaptation.py: Adaptation._place
 * and Adaptation._legs with _stance_foot, _lower_girdles, _follow_drop, _turn, and the leg
 * geometry of encode/leg_geometry.py and encode/joint_rotations.to_world), one character at a
 * time with the arithmetic of the numpy expressions in their order (kernel.h).
 *
 * `_legs` calls the foot contacts (engine/contacts.py, their own stage) in its middle, so it is
 * two calls here: `legs_before` up to the contacts, `legs_after` from them on.
 *
 * numpy runs some branches only when a crowd-wide count is nonzero; here each character
 * decides for itself. Where that changes a result it is said at the place; everywhere else the
 * branch changes nothing for the characters it is not meant for (the same bits).
 */
#include "kernel.h"

/* encode/leg_geometry.REACH_TOLERANCE */
#define REACH_TOLERANCE 1e-9
/* engine/adaptation.GIRDLE_OMEGA, GIRDLE_AHEAD_S, GIRDLE_RELEASE_ACCEL, GIRDLE_RELEASE_OVER,
 * NO_NEED */
#define GIRDLE_OMEGA 20.0
#define GIRDLE_AHEAD_S 0.05
#define GIRDLE_RELEASE_ACCEL 50.0
#define GIRDLE_RELEASE_OVER 0.04
#define NO_NEED -1e9
/* engine/ground.GROUND_OMEGA, MAX_ROLL_SIN */
#define GROUND_OMEGA 15.0
#define MAX_ROLL_SIN 0.5
/* engine/adaptation.FOOT_EASE_S, FOOT_RELEASE */
#define FOOT_EASE_S 0.1
#define FOOT_RELEASE 0.25
/* The characters go by blocks of this many: each pass over a block's rows finds them in cache
 * (~300 kB of arrays a block) from the pass before. */
#define BLOCK 128
/* place's passes take this many characters at a time: its block's trunks, grounds and
 * lookups (~30 kB: 128 made a 66 kB stack frame; a thread's stack may be 128 kB) */
#define PLACE_BLOCK 64

/* v (3, 4, C) of leg `leg` of character c into a[3] (and back) */
INLINE void leg_get(const double *A, int leg, Py_ssize_t c, Py_ssize_t C, double a[3])
{
    for (int i = 0; i < 3; i++)
        a[i] = LEG(A, i, leg, c, C);
}

INLINE void leg_put(double *A, int leg, Py_ssize_t c, Py_ssize_t C, const double a[3])
{
    for (int i = 0; i < 3; i++)
        LEG(A, i, leg, c, C) = a[i];
}

/* leg `leg` of character c's girdles (a shoulder or hip) in the world: body · rest girdle + root */
INLINE void girdle_at(const double *body, const double *girdles, const double *root, int leg,
                      Py_ssize_t c, Py_ssize_t C, double *shoulder)
{
    double r[9], g[3], o[3];
    frame_at(body, c, C, r);
    leg_get(girdles, leg, c, C, g);
    rotate3(r, g, o);
    for (int i = 0; i < 3; i++)
        o[i] += AT2(root, i, c, C);
    leg_put(shoulder, leg, c, C, o);
}

/* leg_geometry.half_plane(axis, plane, plane): plane's part perpendicular to the unit axis,
 * normalized. Its straight-leg fallback (plane along the axis) takes the same vector's
 * perpendicular part again, so it gives these same bits and is not repeated. */
INLINE void half_plane(const double axis[3], const double plane[3], double u[3])
{
    double along = inner3(plane, axis), perp[3];
    for (int i = 0; i < 3; i++)
        perp[i] = plane[i] - along * axis[i];
    unit3(perp, u);
}

/* leg_geometry.two_sphere: the middle joint at r1 from top and r2 from bottom in the
 * half-plane `plane` into out; returns whether it was clamped (then on the axis, dividing it
 * r1 : r2; numpy does that when any joint of the crowd is clamped, on the clamped ones only) */
INLINE int two_sphere(const double top[3], const double bottom[3], double r1, double r2,
                      const double plane[3], double out[3])
{
    double axis[3], a[3];
    for (int i = 0; i < 3; i++)
        a[i] = bottom[i] - top[i];
    double d = unit3(a, axis);
    double rr1 = r1 * r1, term = r2 * r2;
    double z = d * d;
    z += rr1 - term;
    z /= (d > 0.0 ? d : 1.0) * 2.0;
    double y2 = rr1 - z * z;
    int clamped = y2 < np_maximum(rr1, 1e-300) * -REACH_TOLERANCE || d <= 0.0;
    if (clamped) {
        double ratio = np_maximum(r1 + r2, 1e-300);
        ratio = r1 / ratio;
        z = d * ratio;
        y2 = 0.0;
    }
    double y = sqrt(np_maximum(y2, 0.0)), u[3];
    half_plane(axis, plane, u);
    for (int i = 0; i < 3; i++) {
        double p = u[i] * y;
        p += axis[i] * z;
        out[i] = p + top[i];
    }
    return clamped;
}

/* two_sphere's arithmetic for n (≤ BLOCK) characters at once, each step a loop over them
 * (vector instructions; correctly rounded per element: the same bits): the middle joint at
 * r1 from top and r2 from bottom in the half-plane `plane` (rows of n) into out, and whether
 * it was clamped (1.0 or 0.0) */
INLINE void two_sphere_n(int n, const double *const top[3], const double *const bottom[3],
                         const double *r1, const double *r2, const double *const plane[3],
                         double out[3][BLOCK], double clamped[BLOCK])
{
    double a[3][BLOCK], d[BLOCK], q[BLOCK], z[BLOCK], y[BLOCK], m[BLOCK];
    for (int c = 0; c < n; c++) {
        for (int i = 0; i < 3; i++)
            a[i][c] = bottom[i][c] - top[i][c];
        double s = a[0][c] * a[0][c];
        s += a[1][c] * a[1][c];
        d[c] = s + a[2][c] * a[2][c];
    }
    for (int c = 0; c < n; c++)
        d[c] = sqrt(d[c]);
    for (int c = 0; c < n; c++) {
        q[c] = d[c] > 0.0 ? d[c] : 1.0;
        for (int i = 0; i < 3; i++)
            a[i][c] /= q[c]; /* the axis */
        double rr1 = r1[c] * r1[c], term = r2[c] * r2[c];
        double zc = d[c] * d[c];
        zc += rr1 - term;
        zc /= q[c] * 2.0;
        double y2 = rr1 - zc * zc;
        double floor_ = rr1 >= 1e-300 || rr1 != rr1 ? rr1 : 1e-300; /* np_maximum */
        int cl = y2 < floor_ * -REACH_TOLERANCE || d[c] <= 0.0;
        double sum = r1[c] + r2[c];
        double ratio = r1[c] / (sum >= 1e-300 || sum != sum ? sum : 1e-300);
        zc = cl ? d[c] * ratio : zc;
        y2 = cl ? 0.0 : y2;
        z[c] = zc;
        y[c] = y2 >= 0.0 || y2 != y2 ? y2 : 0.0;
        clamped[c] = cl ? 1.0 : 0.0;
    }
    for (int c = 0; c < n; c++)
        y[c] = sqrt(y[c]);
    for (int c = 0; c < n; c++) { /* half_plane */
        double s = plane[0][c] * a[0][c];
        s += plane[1][c] * a[1][c];
        double along = s + plane[2][c] * a[2][c];
        for (int i = 0; i < 3; i++)
            out[i][c] = plane[i][c] - along * a[i][c]; /* (the perpendicular, meanwhile) */
        s = out[0][c] * out[0][c];
        s += out[1][c] * out[1][c];
        m[c] = s + out[2][c] * out[2][c];
    }
    for (int c = 0; c < n; c++)
        m[c] = sqrt(m[c]);
    for (int c = 0; c < n; c++) {
        double norm = m[c] > 0.0 ? m[c] : 1.0;
        for (int i = 0; i < 3; i++) {
            double p = out[i][c] / norm * y[c];
            p += a[i][c] * z[c];
            out[i][c] = p + top[i][c];
        }
    }
}

/* Adaptation._stance_foot for n feet (wrist → tip) at once, each step a loop over them (vector
 * instructions): every pattern's posture computed and the character's chosen (kind: 0 the
 * motion's, as pattern 0 keeps it: numpy's early return when no character has a pattern
 * gives the same bits as its masks for one that has none; 1 pattern 1; 2 patterns 2 and up):
 * the same operations for the chosen one, so the same bits */
INLINE void stance_feet(int n, const double foot[3][BLOCK], const double *raised_min,
                        const double *kind, double *const out[3])
{
    for (int c = 0; c < n; c++) {
        const double f0 = foot[0][c], f1 = foot[1][c], f2 = foot[2][c];
        double length = f0 * f0 + f1 * f1 + f2 * f2;
        length = sqrt(length);
        double horizontal = f0 * f0 + 0.0 * 0.0 + f2 * f2;
        horizontal = sqrt(horizontal);
        horizontal = horizontal > 0.0 ? horizontal : 1.0; /* no horizontal extent */
        const double d0 = f0 / horizontal, d1 = 0.0 / horizontal, d2 = f2 / horizontal;
        double least = np_minimum(raised_min[c], length * 0.95);
        double rise = np_maximum(-f1, least); /* the wrist above the tip */
        double reach = length * length;
        reach -= rise * rise;
        reach = sqrt(np_maximum(reach, 0.0));
        const double k = kind[c];
        out[0][c] = k == 2.0 ? d0 * reach : (k == 1.0 ? d0 * length : f0);
        out[1][c] = k == 2.0 ? -rise : (k == 1.0 ? d1 * length : f1);
        out[2][c] = k == 2.0 ? d2 * reach : (k == 1.0 ? d2 * length : f2);
    }
}

/* adaptation._turn: v turned in place about the unit axis by the angle of (cos, sin) */
INLINE void turn(double v[3], const double axis[3], double cos, double sin)
{
    double along = inner3(axis, v), side[3];
    along *= 1.0 - cos;
    cross3(axis, v, side);
    for (int i = 0; i < 3; i++) {
        double x = v[i] * cos;
        x += side[i] * sin;
        v[i] = x + axis[i] * along;
    }
}

/* Adaptation._follow_drop for the block's characters c0 … c0 + n - 1: their drops (fore,
 * hind: drop, (2, C)) and rates (drop_v) follow the need foreseen GIRDLE_AHEAD_S ahead from
 * each leg's signed need raw[4] and the ones of the last step (before, (4, C), updated), at
 * least the stance legs' need[2]; each step a loop over the block (vector instructions; the
 * branches of one character as selects, the same operations per character) */
INLINE void drops_n(Py_ssize_t c0, int n, Py_ssize_t C, double need[2][BLOCK],
                    double raw[4][BLOCK], double *drop, double *drop_v, double *before,
                    const double *reach2, double dt)
{
    double ahead[4][BLOCK];
    for (int leg = 0; leg < 4; leg++) {
        double *restrict b = before + leg * C + c0, *restrict ah = ahead[leg];
        const double *restrict r = raw[leg];
#pragma GCC ivdep
        for (int c = 0; c < n; c++) {
            double rate = np_maximum(r[c] - b[c], 0.0);
            rate /= dt;
            rate = r[c] > 0.5 * NO_NEED && b[c] > 0.5 * NO_NEED ? rate : 0.0;
            rate *= GIRDLE_AHEAD_S;
            ah[c] = rate + r[c];
            b[c] = r[c];
        }
    }
    const double w = GIRDLE_OMEGA;
    for (int g = 0; g < 2; g++) {
        double *restrict x = drop + g * C + c0, *restrict v = drop_v + g * C + c0;
        const double *restrict want = need[g], *restrict a0 = ahead[2 * g],
                               *restrict a1 = ahead[2 * g + 1];
        const double *restrict r2 = reach2 + 2 * g * C + c0; /* the girdle's left leg's */
        if (dt <= 0.0) {
            for (int c = 0; c < n; c++) {
                x[c] = want[c];
                v[c] = 0.0;
            }
            continue;
        }
#pragma GCC ivdep
        for (int c = 0; c < n; c++) {
            double target = np_maximum(want[c], np_maximum(a0[c], a1[c]));
            double prev = x[c];
            double a = target - x[c];
            a *= w * w;
            a -= v[c] * (2.0 * w);
            /* a drop going down slows at most at max(RELEASE_ACCEL, v² / (2 RELEASE_OVER)) */
            double reach = sqrt(r2[c]);
            double slow = v[c] * v[c];
            slow /= reach * (2.0 * GIRDLE_RELEASE_OVER);
            slow = -np_maximum(slow, reach * GIRDLE_RELEASE_ACCEL);
            a = v[c] > 0.0 && a < slow ? slow : a;
            a *= dt;
            double vn = v[c] + a;
            double xn = x[c] + vn * dt;
            const int binds = xn < want[c]; /* a stance leg's need binds */
            double bound = want[c] - prev;
            bound /= dt;
            vn = binds ? bound : vn;
            xn = binds ? want[c] : xn;
            const int above = xn < 0.0; /* never above the rest height */
            x[c] = above ? 0.0 : xn;
            v[c] = above ? 0.0 : vn;
        }
    }
}

/* Adaptation._blended_wrist for one leg of a character whose posture is a blend: the wrist w
 * (in place) brought nearer the leg's axis (shoulder top, unit direction dir) by the blend's
 * coherence q = |plane_leg| (pw, blending._coherence): its height over the axis times q */
INLINE void blended_wrist(const double top[3], const double dir[3], const double pw[3],
                          double w[3])
{
    double off[3];
    for (int i = 0; i < 3; i++)
        off[i] = w[i] - top[i];
    double along = inner3(off, dir);
    for (int i = 0; i < 3; i++)
        off[i] -= dir[i] * along;
    double q = sqrt(inner3(pw, pw));
    q = np_minimum(q, 1.0);
    q = 1.0 - q;
    for (int i = 0; i < 3; i++)
        w[i] -= off[i] * q;
}

/* Adaptation._planned_fold for one leg in a planned swing: the motion's leg triangle (hip_m,
 * wrist_m, tip_m) scaled onto the hip top and tip as they now are (sides at most up, di),
 * mixed into the wrist w (in place) by sin²(π p), p the swing's progress (land_at +
 * (1 − land_at)·land_u while landing) */
INLINE void planned_fold(const double hip_m[3], const double wrist_m[3], const double tip_m[3],
                         const double top[3], const double tip[3], double up, double di,
                         double progress, int landing, double land_u, double land_at,
                         double w[3])
{
    double side[3], tmp[3], axis[3], fold[3];
    for (int i = 0; i < 3; i++)
        side[i] = wrist_m[i] - hip_m[i];
    double r1 = sqrt(inner3(side, side));
    for (int i = 0; i < 3; i++)
        tmp[i] = tip_m[i] - wrist_m[i];
    double r2 = sqrt(inner3(tmp, tmp));
    for (int i = 0; i < 3; i++)
        tmp[i] = tip_m[i] - hip_m[i];
    double d_m = unit3(tmp, axis);
    /* the plane: the wrist's side off the motion's own axis */
    double along = inner3(side, axis);
    for (int i = 0; i < 3; i++)
        side[i] -= axis[i] * along;
    for (int i = 0; i < 3; i++)
        tmp[i] = tip[i] - top[i];
    double scale = sqrt(inner3(tmp, tmp));
    scale /= np_maximum(d_m, 1e-300);
    r1 *= scale;
    r1 = np_minimum(r1, up);
    r2 *= scale;
    r2 = np_minimum(r2, di);
    two_sphere(top, tip, r1, r2, side, fold);
    double p = land_u * (1.0 - land_at);
    p += land_at;
    if (!landing)
        p = progress;
    p *= M_PI;
    p = sin(p);
    p = p * p;
    for (int i = 0; i < 3; i++) {
        fold[i] -= w[i];
        fold[i] *= p;
        w[i] = fold[i] + w[i];
    }
}

/* A body held in locals: its root, its frame (row-major r[i*3+k], column k an axis) and its
 * four girdle joints. */
typedef struct {
    double root[3], r[9], sh[4][3];
} Trunk;

/* the root and the frame's columns turned about the unit axis by (cos, sin) about pivot */
INLINE void trunk_turn(Trunk *t, const double pivot[3], const double axis[3], double cos,
                       double sin)
{
    double offset[3];
    for (int i = 0; i < 3; i++)
        offset[i] = t->root[i] - pivot[i];
    turn(offset, axis, cos, sin);
    for (int i = 0; i < 3; i++)
        t->root[i] = pivot[i] + offset[i];
    for (int k = 0; k < 3; k++) {
        double column[3] = {t->r[k], t->r[3 + k], t->r[6 + k]};
        turn(column, axis, cos, sin);
        for (int i = 0; i < 3; i++)
            t->r[i * 3 + k] = column[i];
    }
}

/* Adaptation._lower_rigidly on a Trunk (lower_rigidly's arithmetic; the caller puts the
 * girdles back on it) */
INLINE void trunk_lower(Trunk *t, double fore_drop, double hind_drop)
{
    double hind[3], fore[3], trunk[3], axis[3];
    for (int i = 0; i < 3; i++) {
        hind[i] = t->sh[2][i] + t->sh[3][i];
        hind[i] *= 0.5;
        fore[i] = t->sh[0][i] + t->sh[1][i];
        fore[i] *= 0.5;
    }
    hind[1] -= hind_drop;
    for (int i = 0; i < 3; i++)
        trunk[i] = fore[i] - hind[i];
    double length = sqrt(inner3(trunk, trunk));
    double sin = fore_drop - hind_drop;
    sin /= np_maximum(length, 1e-12);
    sin = -clip(sin, -0.5, 0.5);
    double cos = sqrt(1.0 - sin * sin);
    for (int i = 0; i < 3; i++)
        axis[i] = t->r[i * 3 + 2]; /* the body's right: a positive turn lifts the nose */
    t->root[1] -= hind_drop;
    trunk_turn(t, hind, axis, cos, sin);
}

/* Adaptation._lower_rigidly for character c: the body brought down rigidly (up where
 * negative), the hind girdle by translation and the fore one by a pitch about the hind one
 * (root and body in place; the caller puts the shoulders back on the body: girdle_at) */
INLINE void lower_rigidly(Py_ssize_t c, Py_ssize_t C, double *root, double *body,
                          const double *shoulder, double fore_drop, double hind_drop)
{
    Trunk t;
    frame_at(body, c, C, t.r);
    for (int i = 0; i < 3; i++) {
        t.root[i] = AT2(root, i, c, C);
        for (int leg = 0; leg < 4; leg++)
            t.sh[leg][i] = LEG(shoulder, i, leg, c, C);
    }
    trunk_lower(&t, fore_drop, hind_drop);
    for (int i = 0; i < 3; i++) {
        AT2(root, i, c, C) = t.root[i];
        for (int k = 0; k < 3; k++)
            AT3(body, i, k, 3, c, C) = t.r[i * 3 + k];
    }
}

/* terrain_at for n points (x, z) into out, TERRAIN_N at a time, each step a loop over them
 * (vector instructions for the arithmetic; the map's loads one by one): the same operations
 * per point, so the same bits. One point at a time, a lookup's divisions, floors and loads
 * were one chain: place's twelve a character were half of its time. */
#define TERRAIN_N 64
INLINE void terrain_n(const Terrain *T, int n, const double *x, const double *z, double *out)
{
    if (T->kind != 2) {
        for (int c = 0; c < n; c++)
            out[c] = terrain_at(T, x[c], z[c]);
        return;
    }
    const Py_ssize_t rows = T->rows, cols = T->cols, last = rows * cols - 1;
    const double u_hi = (double)cols - 1.0, v_hi = (double)rows - 1.0;
    const double u_top = (double)(cols - 2), v_top = (double)(rows - 2);
    const double *h = T->map;
    for (int c0 = 0; c0 < n; c0 += TERRAIN_N) {
        const int m = n - c0 < TERRAIN_N ? n - c0 : TERRAIN_N;
        const double *xs = x + c0, *zs = z + c0;
        double fu[TERRAIN_N], fv[TERRAIN_N], at[TERRAIN_N], h00[TERRAIN_N], h01[TERRAIN_N],
            h10[TERRAIN_N], h11[TERRAIN_N];
        for (int c = 0; c < m; c++) {
            double u = clip(xs[c] / T->cell, 0.0, u_hi);
            double c_0 = min_of(floor(u), u_top);
            fu[c] = u - c_0;
            double v = clip(zs[c] / T->cell, 0.0, v_hi);
            double r_0 = min_of(floor(v), v_top);
            fv[c] = v - r_0;
            double index = r_0 * (double)cols + c_0;
            /* numpy casts a NaN index to INT64_MIN and `take(mode="clip")` clips it to 0 */
            at[c] = index == index ? index : 0.0;
        }
        for (int c = 0; c < m; c++) {
            Py_ssize_t k = (Py_ssize_t)at[c];
#define TAKE(i) h[(i) < 0 ? 0 : ((i) > last ? last : (i))]
            h00[c] = TAKE(k);
            h01[c] = TAKE(k + 1);
            h10[c] = TAKE(k + cols);
            h11[c] = TAKE(k + cols + 1);
#undef TAKE
        }
        for (int c = 0; c < m; c++) { /* terrain_at's arithmetic, in its order */
            double top = h00[c] * (1.0 - fu[c]);
            top += h01[c] * fu[c];
            double bottom = h10[c] * (1.0 - fu[c]);
            bottom += h11[c] * fu[c];
            double o = top * (1.0 - fv[c]);
            o += T->height;
            out[c0 + c] = o + bottom * fv[c];
        }
    }
}

/* Ground._girdle_grounds for character c: its heading on the ground (into hd: x, z, and f)
 * and the points under each girdle joint (sh, x and z) at −w, 0 and +w along it (w = window)
 * into x[leg][0..2], z[leg][0..2] (their terrain: terrain_n, for a block at once) */
INLINE void girdle_points(const double r[9], const double sh[4][3], const double *window,
                          double *hd, Py_ssize_t c, Py_ssize_t C, double f[2], double x[4][3],
                          double z[4][3])
{
    double f0 = r[0], f1 = r[6];
    double n = f0 * f0;
    n += f1 * f1;
    n = np_maximum(sqrt(n), 1e-300);
    f0 /= n;
    f1 /= n;
    AT2(hd, 0, c, C) = f0;
    AT2(hd, 1, c, C) = f1;
    f[0] = f0;
    f[1] = f1;
    for (int leg = 0; leg < 4; leg++) {
        double gx = sh[leg][0], gz = sh[leg][2];
        double w = AT2(window, leg, c, C);
        x[leg][1] = gx;
        z[leg][1] = gz;
        for (int sign = -1; sign <= 1; sign += 2) {
            double xs = w * f0, zs = w * f1;
            xs *= (double)sign;
            xs += gx;
            zs *= (double)sign;
            zs += gz;
            x[leg][sign + 1] = xs;
            z[leg][sign + 1] = zs;
        }
    }
}

/* Ground._girdle_grounds (from the terrain h under girdle_points' points, and f) and
 * _follow_ground for character c: each girdle joint's ground averaged along the heading, ¼ at
 * −w, ½, ¼ at +w, and its slope along it, followed (gnd, gnd_v: (2, 4, C) state, in place) */
INLINE void follow_grounds(const double h[4][3], const double f[2], const double *window,
                           double *gnd, double *gnd_v, Py_ssize_t c, Py_ssize_t C, double dt,
                           const double moved[2])
{
    double speed = 0.0;
    if (dt > 0.0) { /* the body's speed along its heading */
        speed = moved[0] * f[0];
        speed += moved[1] * f[1];
        speed /= dt;
    }
    for (int leg = 0; leg < 4; leg++) {
        double w = AT2(window, leg, c, C);
        double g = h[leg][1] * 0.5, slope = 0.0;
        slope -= h[leg][0];
        g += h[leg][0] * 0.25;
        slope += h[leg][2];
        g += h[leg][2] * 0.25;
        slope /= w;
        slope *= 0.5;
        const double raw[2] = {g, slope};
        const double rate[2] = {slope * speed, 0.0}; /* the ground's rate; the slope's 0 */
        for (int r = 0; r < 2; r++) {
            double *x = &AT3(gnd, r, leg, 4, c, C), *v = &AT3(gnd_v, r, leg, 4, c, C);
            if (dt <= 0.0) {
                *x = raw[r];
                *v = 0.0;
                continue;
            }
            double a = raw[r] - *x;
            a *= GROUND_OMEGA * GROUND_OMEGA;
            double d = rate[r] - *v;
            d *= 2.0 * GROUND_OMEGA;
            a += d;
            a *= dt;
            *v += a;
            *x += *v * dt;
        }
    }
}

/* ---- k_place */

enum {
    P_VELOCITY, P_HEIGHT, P_FRAME, P_HEADING, P_SIZE, P_GIRDLES, P_POSITION, P_LEVEL,
    P_WINDOW, P_WIDTH, P_GROUND, P_GROUND_V,
    P_ROOT, P_BODY, P_SHOULDER, P_BASE, P_STANCE_GROUND, P_LEG_FRAME, P_HEADING_FLAT, P_N
};

/* place's arrays (the tuple's, by name) */
typedef struct {
    const double *vel, *height, *blended, *heading, *size, *girdles, *level, *window, *width;
    double *position, *gnd, *gnd_v, *root, *body, *shoulder, *base, *stance_ground, *leg_frame,
        *hd;
    Py_ssize_t C;
} Place;

/* Adaptation._place up to the ground for character c: the blended frame made orthonormal,
 * the root integrated from the velocity (position in place; its x, z move into mv), the body
 * (heading · frame) and its girdles in t (x, z on the root's; the rest girdles into g) */
INLINE void place_trunk(const Place *P, Py_ssize_t c, Trunk *t, double g[4][3], double mv[2])
{
    const Py_ssize_t C = P->C;
    double b0[3], b1[3], f[3], up[3], frame[9], h[9], s[3], moved[3], right[3];
    for (int i = 0; i < 3; i++) {
        b0[i] = AT3(P->blended, i, 0, 3, c, C);
        b1[i] = AT3(P->blended, i, 1, 3, c, C);
    }
    /* forward, up ⟂ forward, right = forward × up */
    unit3(b0, f);
    double along = inner3(b1, f);
    for (int i = 0; i < 3; i++)
        up[i] = b1[i] - along * f[i];
    unit3(up, up);
    cross3(f, up, right);
    for (int i = 0; i < 3; i++) {
        frame[i * 3 + 0] = f[i];
        frame[i * 3 + 1] = up[i];
        frame[i * 3 + 2] = right[i];
    }
    /* the root from the velocity in the heading's frame, on the ground plane */
    frame_at(P->heading, c, C, h);
    for (int i = 0; i < 3; i++)
        s[i] = AT2(P->vel, i, c, C) * P->size[c];
    rotate3(h, s, moved);
    moved[1] = 0.0;
    for (int i = 0; i < 3; i++)
        AT2(P->position, i, c, C) += moved[i];
    mv[0] = moved[0];
    mv[1] = moved[2];
    for (int i = 0; i < 3; i++)
        t->root[i] = AT2(P->position, i, c, C);
    for (int k = 0; k < 3; k++) {
        double col[3] = {frame[0 * 3 + k], frame[1 * 3 + k], frame[2 * 3 + k]}, o[3];
        rotate3(h, col, o);
        for (int i = 0; i < 3; i++)
            t->r[i * 3 + k] = o[i];
    }
    for (int leg = 0; leg < 4; leg++) {
        leg_get(P->girdles, leg, c, C, g[leg]);
        rotate3(t->r, g[leg], t->sh[leg]);
        t->sh[leg][0] += t->root[0];
        t->sh[leg][2] += t->root[2];
    }
}

/* A block's trunks component by component (each row a loop over the block's characters:
 * vector instructions): their roots, frames (r[i*3+k], column k an axis) and girdle joints,
 * and the rest girdles g */
typedef struct {
    double root[3][PLACE_BLOCK], r[9][PLACE_BLOCK], sh[4][3][PLACE_BLOCK];
    double g[4][3][PLACE_BLOCK];
} Trunks;

/* the girdles on the body over the block: body · rest girdles g + root (girdle_at's
 * arithmetic) */
INLINE void trunks_girdles(int n, Trunks *T)
{
    for (int leg = 0; leg < 4; leg++)
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < n; c++) {
                double o = T->r[i * 3][c] * T->g[leg][0][c]
                    + T->r[i * 3 + 1][c] * T->g[leg][1][c] + T->r[i * 3 + 2][c] * T->g[leg][2][c];
                T->sh[leg][i][c] = o + T->root[i][c];
            }
}

/* trunk_turn over the block, for the characters `on` (1.0; the others keep theirs) */
INLINE void trunks_turn(int n, Trunks *T, const double pivot[3][PLACE_BLOCK],
                        const double axis[3][PLACE_BLOCK], const double *cos, const double *sin,
                        const double *on)
{
    for (int c = 0; c < n; c++) {
        const double ax[3] = {axis[0][c], axis[1][c], axis[2][c]};
        double offset[3];
        for (int i = 0; i < 3; i++)
            offset[i] = T->root[i][c] - pivot[i][c];
        turn(offset, ax, cos[c], sin[c]);
        for (int i = 0; i < 3; i++)
            T->root[i][c] = on[c] != 0.0 ? pivot[i][c] + offset[i] : T->root[i][c];
        for (int k = 0; k < 3; k++) {
            double column[3] = {T->r[k][c], T->r[3 + k][c], T->r[6 + k][c]};
            turn(column, ax, cos[c], sin[c]);
            for (int i = 0; i < 3; i++)
                T->r[i * 3 + k][c] = on[c] != 0.0 ? column[i] : T->r[i * 3 + k][c];
        }
    }
}

/* trunk_lower over the block (fore and hind drops, rows of n), for the characters `on` */
INLINE void trunks_lower(int n, Trunks *T, const double *fore_drop, const double *hind_drop,
                         const double *on)
{
    double hind[3][PLACE_BLOCK], axis[3][PLACE_BLOCK], cos[PLACE_BLOCK], sin[PLACE_BLOCK];
    for (int c = 0; c < n; c++) {
        double fore[3], trunk[3];
        for (int i = 0; i < 3; i++) {
            hind[i][c] = T->sh[2][i][c] + T->sh[3][i][c];
            hind[i][c] *= 0.5;
            fore[i] = T->sh[0][i][c] + T->sh[1][i][c];
            fore[i] *= 0.5;
        }
        hind[1][c] -= hind_drop[c];
        for (int i = 0; i < 3; i++)
            trunk[i] = fore[i] - hind[i][c];
        double length = sqrt(inner3(trunk, trunk));
        double s = fore_drop[c] - hind_drop[c];
        s /= np_maximum(length, 1e-12);
        s = -clip(s, -0.5, 0.5);
        sin[c] = s;
        cos[c] = sqrt(1.0 - s * s);
        for (int i = 0; i < 3; i++)
            axis[i][c] = T->r[i * 3 + 2][c]; /* the body's right: a positive turn lifts the nose */
        T->root[1][c] = on[c] != 0.0 ? T->root[1][c] - hind_drop[c] : T->root[1][c];
    }
    trunks_turn(n, T, (const double(*)[PLACE_BLOCK])hind, (const double(*)[PLACE_BLOCK])axis,
                cos, sin, on);
}

/* Adaptation._place from the ground on for characters c0 .. c0 + n (T from place_trunk, the
 * girdles' ground followed): the root over the hind girdle's ground, the trunk rolled with it
 * (Ground._roll_rigidly; a level one is left as it is, as numpy's identity turn leaves every
 * value but a zero's sign), base and the ground under the girdles into gd */
INLINE void place_rolls(const Place *P, Py_ssize_t c0, int n, Trunks *T,
                        double gd[4][PLACE_BLOCK])
{
    const Py_ssize_t C = P->C;
    double pivot[3][PLACE_BLOCK], axis[3][PLACE_BLOCK], cos[PLACE_BLOCK], sin[PLACE_BLOCK];
    double on[PLACE_BLOCK];
    for (int c = 0; c < n; c++) {
        for (int leg = 0; leg < 4; leg++)
            gd[leg][c] = AT3(P->gnd, 0, leg, 4, c0 + c, C);
        double b = gd[2][c] + gd[3][c];
        b *= 0.5;
        P->base[c0 + c] = b;
        T->root[1][c] = b + P->height[c0 + c] * P->size[c0 + c];
        for (int leg = 0; leg < 4; leg++)
            T->sh[leg][1][c] += T->root[1][c];
        double s = gd[0][c] - gd[1][c];
        s /= AT2(P->width, 0, c0 + c, C);
        double side = gd[2][c] - gd[3][c];
        side /= AT2(P->width, 1, c0 + c, C);
        s += side;
        s *= 0.5;
        s = clip(s, -MAX_ROLL_SIN, MAX_ROLL_SIN);
        on[c] = s != 0.0 ? 1.0 : 0.0;
        sin[c] = s;
        cos[c] = sqrt(1.0 - s * s);
        for (int i = 0; i < 3; i++) {
            double q = T->sh[0][i][c] + T->sh[1][i][c];
            q += T->sh[2][i][c];
            q += T->sh[3][i][c];
            pivot[i][c] = q * 0.25;
            axis[i][c] = T->r[i * 3][c];
        }
    }
    trunks_turn(n, T, (const double(*)[PLACE_BLOCK])pivot, (const double(*)[PLACE_BLOCK])axis,
                cos, sin, on);
    trunks_girdles(n, T);
}

/* then the fore girdle to its ground by a pitch about the hind one (a level trunk left as it
 * is): the legs' frame */
INLINE void place_pitches(const Place *P, Py_ssize_t c0, int n, Trunks *T,
                          const double gd[4][PLACE_BLOCK])
{
    const Py_ssize_t C = P->C;
    double fore[PLACE_BLOCK], zero[PLACE_BLOCK], on[PLACE_BLOCK];
    for (int c = 0; c < n; c++) {
        double rise = gd[0][c] + gd[1][c];
        rise *= 0.5;
        rise -= P->base[c0 + c];
        on[c] = rise != 0.0 ? 1.0 : 0.0;
        fore[c] = -rise;
        zero[c] = 0.0;
    }
    trunks_lower(n, T, fore, zero, on);
    trunks_girdles(n, T); /* (unturned: the same girdles again) */
    for (int i = 0; i < 9; i++)
        for (int c = 0; c < n; c++)
            P->leg_frame[(Py_ssize_t)i * C + c0 + c] = T->r[i][c];
}

/* then the girdles down to the body's stance levels: the outputs */
INLINE void place_stances(const Place *P, Py_ssize_t c0, int n, Trunks *T,
                          const double gd[4][PLACE_BLOCK])
{
    const Py_ssize_t C = P->C;
    double on[PLACE_BLOCK];
    for (int c = 0; c < n; c++)
        on[c] = 1.0;
    trunks_lower(n, T, P->level + c0, P->level + C + c0, on);
    trunks_girdles(n, T);
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < n; c++)
            AT2(P->root, i, c0 + c, C) = T->root[i][c];
    for (int i = 0; i < 9; i++)
        for (int c = 0; c < n; c++)
            P->body[(Py_ssize_t)i * C + c0 + c] = T->r[i][c];
    for (int leg = 0; leg < 4; leg++) {
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < n; c++)
                LEG(P->shoulder, i, leg, c0 + c, C) = T->sh[leg][i][c];
        for (int c = 0; c < n; c++)
            AT2(P->stance_ground, leg, c0 + c, C) =
                gd[leg][c] + AT2(P->level, 2 + leg, c0 + c, C);
    }
}

/* Every character, a block at a time, in passes over the block (each pass's characters are
 * independent: their chains of roots, divisions and lookups overlap, where one character's
 * whole place is one long chain): the trunks, the terrain under their girdles, the grounds
 * followed; then the roll, the pitch and the stance, each step a loop over the block's
 * trunks (vector instructions) */
INLINE void place_all(const Place *P, const Terrain *Tr, double dt)
{
    for (Py_ssize_t c0 = 0; c0 < P->C; c0 += PLACE_BLOCK) {
        const Py_ssize_t c1 = c0 + PLACE_BLOCK < P->C ? c0 + PLACE_BLOCK : P->C;
        const int n = (int)(c1 - c0);
        Trunks T;
        double mv[PLACE_BLOCK][2], h[PLACE_BLOCK][4][3], f[PLACE_BLOCK][2];
        double gd[4][PLACE_BLOCK];
        double x[PLACE_BLOCK][4][3], z[PLACE_BLOCK][4][3]; /* the points under the girdles */
        for (int c = 0; c < n; c++) {
            Trunk t;
            double g[4][3];
            place_trunk(P, c0 + c, &t, g, mv[c]);
            girdle_points(t.r, t.sh, P->window, P->hd, c0 + c, P->C, f[c], x[c], z[c]);
            for (int i = 0; i < 3; i++) {
                T.root[i][c] = t.root[i];
                for (int leg = 0; leg < 4; leg++) {
                    T.sh[leg][i][c] = t.sh[leg][i];
                    T.g[leg][i][c] = g[leg][i];
                }
            }
            for (int i = 0; i < 9; i++)
                T.r[i][c] = t.r[i];
        }
        terrain_n(Tr, n * 12, &x[0][0][0], &z[0][0][0], &h[0][0][0]);
        for (int c = 0; c < n; c++)
            follow_grounds(h[c], f[c], P->window, P->gnd, P->gnd_v, c0 + c, P->C, dt, mv[c]);
        place_rolls(P, c0, n, &T, gd);
        place_pitches(P, c0, n, &T, (const double(*)[PLACE_BLOCK])gd);
        place_stances(P, c0, n, &T, (const double(*)[PLACE_BLOCK])gd);
    }
}

/* place((velocity, height, blended body, heading, size, girdles, position, stance levels,
 *        ground window, girdle widths, ground and its rate (the girdles' ground state),
 *        root, body, girdles out, base, stance ground, leg frame, heading on the ground),
 *        terrain spec, dt[, binding]): Adaptation._place with engine/ground.py (position and
 *        the ground state in place; a binding from `binding()` keeps the buffers for the next
 *        call) */
CLONES PyObject *k_place(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *spec, *binding = NULL;
    double dt;
    if (!PyArg_ParseTuple(args, "O!O!d|O", &PyTuple_Type, &arrays, &PyTuple_Type, &spec, &dt,
                          &binding))
        return NULL;
    if (PyTuple_GET_SIZE(arrays) != P_N)
        return PyErr_Format(PyExc_ValueError, "engine kernel place: %d arrays expected", P_N);
    Views v;
    views_init(&v, "place");
    Terrain T;
    Py_ssize_t C = length_of(arrays, P_SIZE);
    if (C < 0 || !sizes_ok("place", C, 1) || !views_bind(&v, binding)
        || !terrain_of(&v, spec, &T))
        goto fail;
    Place P = {.C = C};
    int ok = (P.vel = view(&v, arrays, P_VELOCITY, 'd', 3 * C, 0))
        && (P.height = view(&v, arrays, P_HEIGHT, 'd', C, 0))
        && (P.blended = view(&v, arrays, P_FRAME, 'd', 9 * C, 0))
        && (P.heading = view(&v, arrays, P_HEADING, 'd', 9 * C, 0))
        && (P.size = view(&v, arrays, P_SIZE, 'd', C, 0))
        && (P.girdles = view(&v, arrays, P_GIRDLES, 'd', 12 * C, 0))
        && (P.position = view(&v, arrays, P_POSITION, 'd', 3 * C, 1))
        && (P.level = view(&v, arrays, P_LEVEL, 'd', 6 * C, 0))
        && (P.window = view(&v, arrays, P_WINDOW, 'd', 4 * C, 0))
        && (P.width = view(&v, arrays, P_WIDTH, 'd', 2 * C, 0))
        && (P.gnd = view(&v, arrays, P_GROUND, 'd', 8 * C, 1))
        && (P.gnd_v = view(&v, arrays, P_GROUND_V, 'd', 8 * C, 1))
        && (P.root = view(&v, arrays, P_ROOT, 'd', 3 * C, 1))
        && (P.body = view(&v, arrays, P_BODY, 'd', 9 * C, 1))
        && (P.shoulder = view(&v, arrays, P_SHOULDER, 'd', 12 * C, 1))
        && (P.base = view(&v, arrays, P_BASE, 'd', C, 1))
        && (P.stance_ground = view(&v, arrays, P_STANCE_GROUND, 'd', 4 * C, 1))
        && (P.leg_frame = view(&v, arrays, P_LEG_FRAME, 'd', 9 * C, 1))
        && (P.hd = view(&v, arrays, P_HEADING_FLAT, 'd', 2 * C, 1));
    if (!ok)
        goto fail;
    Py_BEGIN_ALLOW_THREADS
    place_all(&P, &T, dt);
    Py_END_ALLOW_THREADS
    views_release(&v);
    Py_RETURN_NONE;
fail:
    views_release(&v);
    return NULL;
}

/* ---- k_legs_before */

enum {
    B_BODY, B_SHOULDER, B_SCALARS, B_LEG_DIRECTION, B_PLANE_LEG, B_TO_TOUCHDOWN, B_RIGID,
    B_UPPER, B_DISTAL, B_RAISED_MIN, B_PATTERN, B_FPS, B_MOTION, B_RATE, B_BLEND_FROM,
    B_EXTRA_MOTION, B_GIRDLE_SHIFT, B_SIZE, B_STANCE_GROUND, B_HEADING_FLAT, B_GROUND,
    B_WRIST, B_EXT, B_FOOT, B_MOVED, B_PLANE_LEG_W, B_SWING_S, B_CHANGING, B_TIP_BASE, B_N
};

/* What legs_before's first pass reads and writes (the crowd's arrays). */
typedef struct {
    const double *body, *scalars, *leg_direction, *plane_leg, *upper, *distal, *girdle_shift,
        *size, *shoulder, *hd, *gnd, *stance_ground;
    const char *rigid;
    double *plane_w, *ext, *moved, *tip_base, *wrist, *foot;
    Py_ssize_t C;
} Axes;

/* component i of leg `leg` of a (3, 4, C) array from character c0 on */
#define ROW(A, i) ((A) + ((Py_ssize_t)(i) * 4 + leg) * C + c0)

/* v = r · u over the block (rotate3's arithmetic; r the body's rows (3, 3, C) from c0) */
INLINE void rotate_n(int n, const double *r, Py_ssize_t C, Py_ssize_t c0, const double *u[3],
                     double v[3][BLOCK])
{
    for (int i = 0; i < 3; i++) {
        const double *r0 = r + ((Py_ssize_t)i * 3 + 0) * C + c0;
        const double *r1 = r + ((Py_ssize_t)i * 3 + 1) * C + c0;
        const double *r2 = r + ((Py_ssize_t)i * 3 + 2) * C + c0;
        for (int c = 0; c < n; c++)
            v[i][c] = r0[c] * u[0][c] + r1[c] * u[1][c] + r2[c] * u[2][c];
    }
}

/* v / where(|v| > 0, |v|, 1) in place over the block (unit3's arithmetic), |v| into norm */
INLINE void unit_n(int n, double v[3][BLOCK], double norm[BLOCK])
{
    for (int c = 0; c < n; c++)
        norm[c] = v[0][c] * v[0][c] + v[1][c] * v[1][c] + v[2][c] * v[2][c];
    for (int c = 0; c < n; c++)
        norm[c] = sqrt(norm[c]);
    for (int c = 0; c < n; c++) {
        double d = norm[c] > 0.0 ? norm[c] : 1.0;
        for (int i = 0; i < 3; i++)
            v[i][c] /= d;
    }
}

/* legs_before's first pass for leg `leg` of characters c0 .. c0 + n, each step over them at
 * once: the leg's direction in the world with its girdle's shift (Adaptation._shifted_leg),
 * the tip on it (wrist_from_scalars), the ground under the tip (Ground._tip_ground), the
 * wrist plane; the direction and the radii kept meanwhile in the wrist and foot outputs */
INLINE void leg_axes(const Axes *A, int leg, Py_ssize_t c0, int n)
{
    const Py_ssize_t C = A->C;
    const double *u[3];
    double dir[3][BLOCK], v[3][BLOCK], norm[BLOCK];
    for (int i = 0; i < 3; i++)
        u[i] = ROW(A->leg_direction, i);
    rotate_n(n, A->body, C, c0, u, dir);
    unit_n(n, dir, norm);
    for (int i = 0; i < 3; i++)
        u[i] = ROW(A->plane_leg, i);
    rotate_n(n, A->body, C, c0, u, v);
    for (int i = 0; i < 3; i++)
        for (int c = 0; c < n; c++)
            ROW(A->plane_w, i)[c] = v[i][c];
    for (int i = 0; i < 3; i++)
        u[i] = ROW(A->girdle_shift, i);
    rotate_n(n, A->body, C, c0, u, v); /* the girdle's shift, then the leg plus it */
    const double *up = A->upper + (Py_ssize_t)leg * C + c0;
    const double *di = A->distal + (Py_ssize_t)leg * C + c0;
    const double *s2 = ROW(A->scalars, 2), *size = A->size + c0;
    for (int c = 0; c < n; c++) {
        double limb = up[c] + di[c];
        limb *= s2[c] <= 1.0 || s2[c] != s2[c] ? s2[c] : 1.0; /* np_minimum */
        for (int i = 0; i < 3; i++) {
            double sh = v[i][c] * size[c];
            double lv = dir[i][c] * limb;
            v[i][c] = lv + sh;
        }
    }
    unit_n(n, v, norm);
    const double *s0 = ROW(A->scalars, 0), *s1 = ROW(A->scalars, 1);
    const char *rigid = A->rigid + (Py_ssize_t)leg * C + c0;
    const double *hd0 = A->hd + c0, *hd1 = A->hd + C + c0;
    const double *slope = A->gnd + ((Py_ssize_t)4 + leg) * C + c0; /* (1, leg): the slope */
    const double *stance = A->stance_ground + (Py_ssize_t)leg * C + c0;
    double *tip_base = A->tip_base + (Py_ssize_t)leg * C + c0;
    for (int c = 0; c < n; c++) {
        double limb = up[c] + di[c];
        double reach = norm[c] / limb;
        limb *= reach <= 1.0 || reach != reach ? reach : 1.0;
        double tip[3], top[3];
        for (int i = 0; i < 3; i++) {
            top[i] = ROW(A->shoulder, i)[c];
            tip[i] = top[i] + limb * v[i][c];
            ROW(A->ext, i)[c] = tip[i];
            ROW(A->moved, i)[c] = tip[i];
            ROW(A->wrist, i)[c] = v[i][c];
        }
        double along = tip[0] - top[0];
        along *= hd0[c];
        double d2 = tip[2] - top[2];
        d2 *= hd1[c];
        along += d2;
        along *= slope[c];
        tip_base[c] = stance[c] + along;
        double m0 = s0[c] <= 1.0 || s0[c] != s0[c] ? s0[c] : 1.0;
        double m1 = s1[c] <= 1.0 || s1[c] != s1[c] ? s1[c] : 1.0;
        ROW(A->foot, 0)[c] = up[c] * m0;
        ROW(A->foot, 1)[c] = di[c] * (rigid[c] ? 1.0 : m1);
    }
}
#undef ROW

/* What legs_before's wrists pass reads (the crowd's arrays, and its own outputs of the pass
 * before). */
typedef struct {
    const double *shoulder, *ext, *plane_w, *raised_min, *to_touchdown, *fps, *rate;
    const int64_t *motion, *pattern;
    const char *changing;
    Py_ssize_t M, C;
} Wrists;

/* leg `leg` of characters c0 .. c0 + n: the wrist by two spheres (two_sphere_n; the leg's
 * direction and the radii in, from the pass before, in wrist and foot), brought to the leg's
 * axis where the posture is a blend; the stance foot; the time to the next touchdown */
INLINE void leg_feet(const Wrists *F, int leg, Py_ssize_t c0, int n, double *wrist,
                     double *foot, double *swing_s)
{
    const Py_ssize_t C = F->C;
    const double *top[3], *tip[3], *plane[3];
    for (int i = 0; i < 3; i++) {
        const Py_ssize_t o = ((Py_ssize_t)i * 4 + leg) * C + c0;
        top[i] = F->shoulder + o, tip[i] = F->ext + o, plane[i] = F->plane_w + o;
    }
    double wrists[3][BLOCK], unused[BLOCK];
    two_sphere_n(n, top, tip, foot + (Py_ssize_t)leg * C + c0,
                 foot + ((Py_ssize_t)4 + leg) * C + c0, plane, wrists, unused);
    double ft[3][BLOCK], raised[BLOCK], kind[BLOCK];
    for (int k = 0; k < n; k++) {
        const Py_ssize_t c = c0 + k;
        double w[3], t[3], d[3], pw[3];
        for (int i = 0; i < 3; i++) {
            w[i] = wrists[i][k];
            t[i] = top[i][k];
            pw[i] = plane[i][k];
            d[i] = LEG(wrist, i, leg, c, C);
        }
        if (F->changing[c]) /* its wrist plane is a blend */
            blended_wrist(t, d, pw, w);
        leg_put(wrist, leg, c, C, w);
        for (int i = 0; i < 3; i++)
            ft[i][k] = tip[i][k] - w[i];
        raised[k] = AT2(F->raised_min, leg, c, C);
        const int64_t pattern = F->pattern[c];
        kind[k] = pattern >= 2 ? 2.0 : (pattern == 1 ? 1.0 : 0.0);
        /* the time to the foot's next touchdown, at the rate of the motion it counts in
         * (motion and rate: adaptation._swing_clock's), no less than SWING_RATE_FLOOR of that
         * motion's own (adaptation.py) */
        const Py_ssize_t M = F->M;
        int64_t m = F->motion[c] < 0 ? 0 : (F->motion[c] >= M ? M - 1 : F->motion[c]);
        double rate_c = np_maximum(F->fps[m] * np_maximum(F->rate[c], 0.25), 1e-9);
        AT2(swing_s, leg, c, C) = AT2(F->to_touchdown, leg, c, C) / rate_c;
    }
    double *out[3];
    for (int i = 0; i < 3; i++)
        out[i] = foot + ((Py_ssize_t)i * 4 + leg) * C + c0;
    stance_feet(n, (const double(*)[BLOCK])ft, raised, kind, out);
}

/* legs_before((leg frame, shoulder, leg_scalars, leg_direction, plane_leg, to_touchdown, rigid,
 *              upper, distal, raised_min, pattern, bank fps, motion, rate, blend_from,
 *              extra_motion, girdle_shift, size, stance ground, heading on the ground,
 *              the girdles' ground state, wrist, ext, stance foot, moved tip, plane_leg world, swing_s,
 *              changing), t[, binding]): Adaptation._legs up to the contacts */
CLONES PyObject *k_legs_before(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *binding = NULL;
    double t;
    if (!PyArg_ParseTuple(args, "O!d|O", &PyTuple_Type, &arrays, &t, &binding))
        return NULL;
    if (PyTuple_GET_SIZE(arrays) != B_N)
        return PyErr_Format(PyExc_ValueError, "engine kernel legs_before: %d arrays expected",
                            B_N);
    Views v = {.stage = "legs_before"};
    Py_ssize_t C = length_of(arrays, B_RATE), M = length_of(arrays, B_FPS);
    Py_ssize_t E = length_of(arrays, B_EXTRA_MOTION);
    if (C < 0 || M < 0 || E < 0 || !sizes_ok("legs_before", C, 1)
        || !sizes_ok("legs_before", M, 1) || !sizes_ok("legs_before", E, C)
        || !views_bind(&v, binding))
        goto fail;
    if (M == 0) {
        PyErr_SetString(PyExc_ValueError, "engine kernel legs_before: no motions");
        goto fail;
    }
    VIEW(body, const double, &v, arrays, B_BODY, 'd', 9 * C, 0);
    VIEW(shoulder, const double, &v, arrays, B_SHOULDER, 'd', 12 * C, 0);
    VIEW(scalars, const double, &v, arrays, B_SCALARS, 'd', 12 * C, 0);
    VIEW(leg_direction, const double, &v, arrays, B_LEG_DIRECTION, 'd', 12 * C, 0);
    VIEW(plane_leg, const double, &v, arrays, B_PLANE_LEG, 'd', 12 * C, 0);
    VIEW(to_touchdown, const double, &v, arrays, B_TO_TOUCHDOWN, 'd', 4 * C, 0);
    VIEW(rigid, const char, &v, arrays, B_RIGID, '?', 4 * C, 0);
    VIEW(upper, const double, &v, arrays, B_UPPER, 'd', 4 * C, 0);
    VIEW(distal, const double, &v, arrays, B_DISTAL, 'd', 4 * C, 0);
    VIEW(raised_min, const double, &v, arrays, B_RAISED_MIN, 'd', 4 * C, 0);
    VIEW(pattern, const int64_t, &v, arrays, B_PATTERN, 'q', C, 0);
    VIEW(fps, const double, &v, arrays, B_FPS, 'd', M, 0);
    VIEW(motion, const int64_t, &v, arrays, B_MOTION, 'q', C, 0);
    VIEW(rate, const double, &v, arrays, B_RATE, 'd', C, 0);
    VIEW(blend_from, const double, &v, arrays, B_BLEND_FROM, 'd', C, 0);
    VIEW(extra, const int64_t, &v, arrays, B_EXTRA_MOTION, 'q', E * C, 0);
    VIEW(girdle_shift, const double, &v, arrays, B_GIRDLE_SHIFT, 'd', 12 * C, 0);
    VIEW(size, const double, &v, arrays, B_SIZE, 'd', C, 0);
    VIEW(stance_ground, const double, &v, arrays, B_STANCE_GROUND, 'd', 4 * C, 0);
    VIEW(hd, const double, &v, arrays, B_HEADING_FLAT, 'd', 2 * C, 0);
    VIEW(gnd, const double, &v, arrays, B_GROUND, 'd', 8 * C, 0);
    VIEW(wrist, double, &v, arrays, B_WRIST, 'd', 12 * C, 1);
    VIEW(ext, double, &v, arrays, B_EXT, 'd', 12 * C, 1);
    VIEW(foot, double, &v, arrays, B_FOOT, 'd', 12 * C, 1);
    VIEW(moved, double, &v, arrays, B_MOVED, 'd', 12 * C, 1);
    VIEW(plane_w, double, &v, arrays, B_PLANE_LEG_W, 'd', 12 * C, 1);
    VIEW(swing_s, double, &v, arrays, B_SWING_S, 'd', 4 * C, 1);
    VIEW(changing, char, &v, arrays, B_CHANGING, '?', C, 1);
    VIEW(tip_base, double, &v, arrays, B_TIP_BASE, 'd', 4 * C, 1);
    const Axes A = {body, scalars, leg_direction, plane_leg, upper, distal, girdle_shift, size,
                    shoulder, hd, gnd, stance_ground, rigid, plane_w, ext, moved, tip_base,
                    wrist, foot, C};
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t c0 = 0; c0 < C; c0 += BLOCK) { /* a block's rows stay in cache */
        const Py_ssize_t c1 = c0 + BLOCK < C ? c0 + BLOCK : C;
        for (Py_ssize_t c = c0; c < c1; c++) {
            /* the posture is changing: a gait change blending (from its switch on) or actions */
            int change = isfinite(blend_from[c]) && blend_from[c] <= t;
            for (Py_ssize_t k = 0; k < E; k++)
                change |= AT2(extra, k, c, C) >= 0;
            changing[c] = (char)change;
        }
        /* leg by leg, then character by character: each array row in order (fewer memory
         * streams than the four legs of a character at once). First the leg's direction, tip
         * and wrist plane (the direction and the radii kept meanwhile in the wrist and foot
         * outputs), then the wrists, the block's at once (leg_feet), and the feet */
        for (int leg = 0; leg < 4; leg++)
            leg_axes(&A, leg, c0, (int)(c1 - c0));
        for (int leg = 0; leg < 4; leg++)
            leg_feet(&(const Wrists){shoulder, ext, plane_w, raised_min, to_touchdown, fps, rate,
                                   motion, pattern, changing, M, C},
                     leg, c0, (int)(c1 - c0), wrist, foot, swing_s);
    }
    Py_END_ALLOW_THREADS
    views_release(&v);
    Py_RETURN_NONE;
fail:
    views_release(&v);
    return NULL;
}

/* ---- k_legs_after */

enum {
    A_ROOT, A_BODY, A_SHOULDER, A_WRIST, A_EXT, A_MOVED, A_FOOT, A_PLANTED, A_TIP_GROUND,
    A_DROP, A_DROP_V, A_REACH2, A_REACH_MAX, A_UPPER, A_LENGTHS, A_GIRDLES, A_RIGID,
    A_PLANE_UPPER, A_PLANE_DISTAL, A_PLANE_LEG_W, A_DISTAL, A_PLANNED, A_PROGRESS, A_LANDING,
    A_LAND_U, A_PATTERN, A_DOWN_S, A_RAW_NEED, A_ELBOW, A_PHALANX, A_CLAMPED, A_N
};

/* 3u² − 2u³ of u clipped to 0…1, in numpy's order */
INLINE double smoothstep01(double u)
{
    u = clip(u, 0.0, 1.0);
    double m = u * -2.0;
    m += 3.0;
    m *= u;
    m *= u;
    return m;
}


/* What legs_after's wrists pass reads and writes (the crowd's arrays). */
typedef struct {
    const double *shoulder, *ext, *moved, *foot, *down_s, *progress;
    const char *planted;
    const int64_t *pattern;
    double *wrist, *elbow, *phalanx;
    Py_ssize_t C;
} Follow;

#define ROW(A, i) ((A) + ((Py_ssize_t)(i) * 4 + leg) * C + c0)

/* Leg `leg`'s wrists of the block's characters (from c0) after the contacts: the wrist
 * follows its tip (the contacts moved it); a planted foot keeps its posture, eased in after
 * touchdown and out after lift-off where it is not the motion's (numpy eases when any
 * character has a pattern: for one without, by a shift of 0). The motion's hip and wrist go
 * into the elbow and phalanx outputs (for a planned swing's fold; every one is written
 * later). Each step a loop over the block, a character's branches as selects. */
INLINE void leg_wrists(const Follow *F, int leg, Py_ssize_t c0, int n)
{
    const Py_ssize_t C = F->C, o = (Py_ssize_t)leg * C + c0;
    const char *restrict planted = F->planted + o;
    const int64_t *restrict pattern = F->pattern + c0;
    const double *restrict down_s = F->down_s + o, *restrict progress = F->progress + o;
    /* Adaptation._eased_foot's weight β of a foot's stance posture: a smoothstep over
     * FOOT_EASE_S after touchdown (down_s) while planted, falling back over FOOT_RELEASE of
     * the swing from the β its stance reached (down_s counts on through the swing) */
    double beta[BLOCK];
#pragma GCC ivdep
    for (int c = 0; c < n; c++) {
        double held = smoothstep01(down_s[c] / FOOT_EASE_S);
        double released = np_minimum(1.0 - smoothstep01(progress[c] / FOOT_RELEASE), held);
        beta[c] = planted[c] ? held : released;
    }
    for (int i = 0; i < 3; i++) {
        const double *restrict tip = ROW(F->ext, i), *restrict tip_m = ROW(F->moved, i),
                               *restrict foot = ROW(F->foot, i), *restrict top = ROW(F->shoulder, i);
        double *restrict wrist = ROW(F->wrist, i), *restrict hip_m = ROW(F->elbow, i),
                         *restrict wrist_m = ROW(F->phalanx, i);
#pragma GCC ivdep
        for (int c = 0; c < n; c++) {
            double w_m = wrist[c];
            hip_m[c] = top[c];
            wrist_m[c] = w_m;
            double w = w_m + (tip[c] - tip_m[c]);
            double ft = foot[c];
            double shift = ft - (tip_m[c] - w_m);
            shift *= beta[c];
            const int eased = pattern[c] != 0;
            double w_eased = w - shift, ft_eased = (tip_m[c] - w_m) + shift;
            w = eased ? w_eased : w;
            ft = eased ? ft_eased : ft;
            wrist[c] = planted[c] ? tip[c] - ft : w;
        }
    }
}
#undef ROW

/* What Adaptation._lower_girdles reads and writes (the crowd's arrays). */
typedef struct {
    double *root, *body, *drop, *drop_v, *raw_need, *shoulder;
    const double *wrist, *reach2, *progress, *down_s;
    const char *planted;
    Py_ssize_t C;
} Girdles;

#define ROW(A, i) ((A) + ((Py_ssize_t)(i) * 4 + leg) * C + c0)

/* Leg `leg`'s signed need of the block's characters (from c0): how far its girdle must come
 * down for the wrist to be within the upper leg's reach (need, the stance legs', else 0;
 * foreseen, also the second halves of swings', else NO_NEED); a touchdown's raw need reset
 * (no rate across it). A loop over the block (vector instructions). */
INLINE void leg_needs(const Girdles *G, int leg, Py_ssize_t c0, int n, double need[BLOCK],
                      double foreseen[BLOCK])
{
    const Py_ssize_t C = G->C;
    const double *restrict s0 = ROW(G->shoulder, 0), *restrict s1 = ROW(G->shoulder, 1),
                           *restrict s2 = ROW(G->shoulder, 2), *restrict w0 = ROW(G->wrist, 0),
                           *restrict w1 = ROW(G->wrist, 1), *restrict w2 = ROW(G->wrist, 2);
    const Py_ssize_t o = (Py_ssize_t)leg * C + c0;
    const char *restrict planted = G->planted + o;
    const double *restrict reach2 = G->reach2 + o, *restrict progress = G->progress + o,
                           *restrict down_s = G->down_s + o;
    double *restrict raw = G->raw_need + o;
#pragma GCC ivdep
    for (int c = 0; c < n; c++) {
        double v0 = s0[c] - w0[c], vu = s1[c] - w1[c], v2 = s2[c] - w2[c];
        double horiz2 = v0 * v0 + vu * vu + v2 * v2; /* inner3's order */
        horiz2 -= vu * vu;
        horiz2 = np_maximum(horiz2, 0.0);
        const int reach = horiz2 <= reach2[c], stance = planted[c] != 0;
        double m = reach2[c] - horiz2;
        m = sqrt(np_maximum(m, 0.0));
        m = vu - m;
        foreseen[c] = reach & (stance | (progress[c] >= 0.5)) ? m : NO_NEED;
        need[c] = reach & stance ? m : 0.0;
        raw[c] = stance & (down_s[c] <= 0.0) ? NO_NEED : raw[c];
    }
}
#undef ROW

/* Adaptation._lower_girdles for the block's characters c0 … c0 + n - 1: the drop the stance
 * legs need follows (_follow_drop: drops_n); a dropping body comes down rigidly, the hind
 * girdle by translation and the fore one by a pitch about the hind girdle (root and body in
 * place; the caller then puts the shoulders of a character that dropped on its body:
 * girdle_at).
 *
 * numpy moves the whole crowd when any character drops; here a character that does not drop
 * is left as it is. numpy's identity turn gives it back its root as hind + (root − hind) and
 * its shoulders from that root: the same to rounding (~1e-16 of the body's place). */
INLINE void lower_girdles_n(const Girdles *G, Py_ssize_t c0, int n, double dt)
{
    const Py_ssize_t C = G->C;
    double need[4][BLOCK], foreseen[4][BLOCK], want[2][BLOCK];
    for (int leg = 0; leg < 4; leg++)
        leg_needs(G, leg, c0, n, need[leg], foreseen[leg]);
    for (int g = 0; g < 2; g++)
        for (int c = 0; c < n; c++)
            want[g][c] = np_maximum(np_maximum(need[2 * g][c], need[2 * g + 1][c]), 0.0);
    drops_n(c0, n, C, want, foreseen, G->drop, G->drop_v, G->raw_need, G->reach2, dt);
    for (int c = 0; c < n; c++) {
        double fore_drop = AT2(G->drop, 0, c0 + c, C), hind_drop = AT2(G->drop, 1, c0 + c, C);
        if (fore_drop > 0.0 || hind_drop > 0.0)
            lower_rigidly(c0 + c, C, G->root, G->body, G->shoulder, fore_drop, hind_drop);
        /* (its shoulders from the body: girdle_at, leg by leg, after every character's drop) */
    }
}

/* What legs_after's joints pass reads (the crowd's arrays). */
typedef struct {
    const double *shoulder, *wrist, *ext, *lengths;
    const char *rigid, *planted;
    Py_ssize_t C;
} Joints;

/* the elbow and the phalanx joint of leg `leg` of characters c0 .. c0 + n by two spheres (the
 * half-planes in, the joints out of elbow and phalanx), the phalanx on the tip for a rigid
 * leg; clamped (in place) where the elbow is, and only for a planted foot */
INLINE void leg_joints(const Joints *J, int leg, Py_ssize_t c0, int n, double *elbow,
                       double *phalanx, char *clamped)
{
    const Py_ssize_t C = J->C;
    const double *sh[3], *wr[3], *ex[3], *pe[3], *pp[3];
    for (int i = 0; i < 3; i++) {
        const Py_ssize_t o = ((Py_ssize_t)i * 4 + leg) * C + c0;
        sh[i] = J->shoulder + o, wr[i] = J->wrist + o, ex[i] = J->ext + o;
        pe[i] = elbow + o, pp[i] = phalanx + o;
    }
#define SEGMENT(s) (J->lengths + ((Py_ssize_t)(s) * 4 + leg) * C + c0)
    double el[3][BLOCK], ph[3][BLOCK], met[BLOCK], unused[BLOCK];
    two_sphere_n(n, sh, wr, SEGMENT(0), SEGMENT(1), pe, el, met);
    two_sphere_n(n, wr, ex, SEGMENT(2), SEGMENT(3), pp, ph, unused);
#undef SEGMENT
    /* (component by component, and the flags without branches: vector loops) */
    const char *rigid = J->rigid + (Py_ssize_t)leg * C + c0;
    const char *planted = J->planted + (Py_ssize_t)leg * C + c0;
    char *cl = clamped + (Py_ssize_t)leg * C + c0;
    for (int i = 0; i < 3; i++) {
        double *restrict e = elbow + ((Py_ssize_t)i * 4 + leg) * C + c0;
        double *restrict p = phalanx + ((Py_ssize_t)i * 4 + leg) * C + c0;
        for (int c = 0; c < n; c++)
            e[c] = el[i][c];
        for (int c = 0; c < n; c++)
            p[c] = rigid[c] ? ex[i][c] : ph[i][c];
    }
    for (int c = 0; c < n; c++)
        cl[c] = (char)(((cl[c] != 0) | (met[c] != 0.0)) & (planted[c] != 0));
}

/* What legs_after's reach pass reads and writes (the crowd's arrays). */
typedef struct {
    const double *body, *shoulder, *moved, *tip_ground, *reach_max, *upper, *distal,
        *plane_upper, *plane_distal, *plane_leg, *progress, *land_u;
    const char *planted, *planned, *landing;
    double *wrist, *ext, *elbow, *phalanx;
    char *clamped;
    Py_ssize_t C;
} Reach;

#define ROW(A, i) ((A) + ((Py_ssize_t)(i) * 4 + leg) * C + c0)

/* legs_after's reach pass for leg `leg` of characters c0 .. c0 + n, each step over them at
 * once but a planned swing's fold: a swing foot kept above the terrain, a planned swing
 * folded as the motion (the motion's hip and wrist in the elbow and phalanx outputs), the
 * reach clamp (a wrist out of the upper leg's reach back on its sphere), the half-planes of
 * the elbow and the phalanx joint (into their outputs, for the joints pass) */
INLINE void leg_reach(const Reach *R, int leg, Py_ssize_t c0, int n, double land_at)
{
    const Py_ssize_t C = R->C;
    const char *planted = R->planted + (Py_ssize_t)leg * C + c0;
    const char *planned = R->planned + (Py_ssize_t)leg * C + c0;
    const double *ground = R->tip_ground + (Py_ssize_t)leg * C + c0;
    const double *upper = R->upper + (Py_ssize_t)leg * C + c0;
    double w[3][BLOCK], tip[3][BLOCK], d[3][BLOCK], dist[BLOCK], pu[3][BLOCK], pd[3][BLOCK];
    int folds = 0;
    for (int c = 0; c < n; c++) {
        double lift = ground[c] - ROW(R->ext, 1)[c];
        lift = lift >= 0.0 || lift != lift ? lift : 0.0; /* np_maximum */
        lift = planted[c] ? 0.0 : lift;
        for (int i = 0; i < 3; i++) {
            tip[i][c] = ROW(R->ext, i)[c];
            w[i][c] = ROW(R->wrist, i)[c];
        }
        tip[1][c] += lift;
        w[1][c] += lift;
        folds |= planned[c] && !planted[c];
    }
    for (int c = 0; folds && c < n; c++) /* a planned swing folds as the motion */
        if (planned[c] && !planted[c]) {
            const Py_ssize_t k = (Py_ssize_t)leg * C + c0 + c;
            double hip_m[3], wrist_m[3], tip_m[3], top[3], tc[3], wc[3];
            for (int i = 0; i < 3; i++) {
                hip_m[i] = ROW(R->elbow, i)[c], wrist_m[i] = ROW(R->phalanx, i)[c];
                tip_m[i] = ROW(R->moved, i)[c], top[i] = ROW(R->shoulder, i)[c];
                tc[i] = tip[i][c], wc[i] = w[i][c];
            }
            planned_fold(hip_m, wrist_m, tip_m, top, tc, upper[c], R->distal[k],
                         R->progress[k], R->landing[k], R->land_u[k], land_at, wc);
            for (int i = 0; i < 3; i++)
                w[i][c] = wc[i];
        }
    for (int c = 0; c < n; c++) {
        for (int i = 0; i < 3; i++)
            d[i][c] = w[i][c] - ROW(R->shoulder, i)[c];
        dist[c] = d[0][c] * d[0][c] + d[1][c] * d[1][c] + d[2][c] * d[2][c];
    }
    for (int c = 0; c < n; c++)
        dist[c] = sqrt(dist[c]);
    const double *reach_max = R->reach_max + (Py_ssize_t)leg * C + c0;
    for (int c = 0; c < n; c++) { /* the reach clamp (numpy's unit() direction) */
        const int clamp = dist[c] > reach_max[c];
        double norm = dist[c] > 0.0 ? dist[c] : 1.0;
        for (int i = 0; i < 3; i++) {
            double on = d[i][c] / norm * upper[c];
            on += ROW(R->shoulder, i)[c];
            w[i][c] = clamp ? on : w[i][c];
        }
        R->clamped[(Py_ssize_t)leg * C + c0 + c] = (char)clamp;
    }
    const double *u[3];
    for (int i = 0; i < 3; i++)
        u[i] = ROW(R->plane_upper, i);
    rotate_n(n, R->body, C, c0, u, pu);
    for (int i = 0; i < 3; i++)
        u[i] = ROW(R->plane_distal, i);
    rotate_n(n, R->body, C, c0, u, pd);
    for (int c = 0; c < n; c++) {
        const int none = !(pd[0][c] != 0.0 || pd[1][c] != 0.0 || pd[2][c] != 0.0);
        for (int i = 0; i < 3; i++) { /* (no distal plane stored: the leg's) */
            ROW(R->ext, i)[c] = tip[i][c];
            ROW(R->wrist, i)[c] = w[i][c];
            ROW(R->elbow, i)[c] = pu[i][c];
            ROW(R->phalanx, i)[c] = none ? ROW(R->plane_leg, i)[c] : pd[i][c];
        }
    }
}
#undef ROW

/* legs_after's passes, a block of characters at a time (its rows stay in cache): leg by
 * leg where the legs are apart (each array row in order: fewer memory streams), the girdles,
 * which join a character's legs, between */
CLONES static void legs_after_all(const Follow *F, const Girdles *G, const Reach *R,
                                  const Joints *J, const double *girdles, double dt,
                                  double land_at)
{
    const Py_ssize_t C = F->C;
    for (Py_ssize_t c0 = 0; c0 < C; c0 += BLOCK) {
        const Py_ssize_t c1 = c0 + BLOCK < C ? c0 + BLOCK : C;
        const int n = (int)(c1 - c0);
        for (int leg = 0; leg < 4; leg++)
            leg_wrists(F, leg, c0, n);
        lower_girdles_n(G, c0, n, dt);
        for (int leg = 0; leg < 4; leg++)
            for (Py_ssize_t c = c0; c < c1; c++)
                if (AT2(G->drop, 0, c, C) > 0.0 || AT2(G->drop, 1, c, C) > 0.0) /* it dropped */
                    girdle_at(G->body, girdles, G->root, leg, c, C, G->shoulder);
        for (int leg = 0; leg < 4; leg++)
            leg_reach(R, leg, c0, n, land_at);
        /* the joints by two spheres, in a pass of their own, each operation over the block's
         * characters at once (vector instructions) */
        for (int leg = 0; leg < 4; leg++)
            leg_joints(J, leg, c0, n, R->elbow, R->phalanx, R->clamped);
    }
}

/* legs_after((root, body, shoulder, wrist, ext, moved tip, stance foot, planted, tip_ground,
 *             drop, drop_v, reach2, reach_max, upper, lengths, girdles, rigid, plane_upper,
 *             plane_distal, plane_leg world, distal, the contacts' planned, progress, landing
 *             and land_u, pattern, the contacts' down_s, the raw need, elbow, phalanx,
 *             clamped), dt, C,
 *             contacts.LAND_AT[, binding]):
 * Adaptation._legs from the contacts on (root, body, shoulder, wrist, ext, drop in place) */
PyObject *k_legs_after(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *binding = NULL;
    double dt, land_at;
    Py_ssize_t C; /* the characters (every array's size is checked against it) */
    if (!PyArg_ParseTuple(args, "O!dnd|O", &PyTuple_Type, &arrays, &dt, &C, &land_at,
                          &binding))
        return NULL;
    if (PyTuple_GET_SIZE(arrays) != A_N)
        return PyErr_Format(PyExc_ValueError, "engine kernel legs_after: %d arrays expected",
                            A_N);
    if (C < 0)
        return PyErr_Format(PyExc_ValueError, "engine kernel legs_after: %zd characters", C);
    if (!sizes_ok("legs_after", C, 1))
        return NULL;
    Views v = {.stage = "legs_after"};
    if (!views_bind(&v, binding))
        goto fail;
    VIEW(root, double, &v, arrays, A_ROOT, 'd', 3 * C, 1);
    VIEW(body, double, &v, arrays, A_BODY, 'd', 9 * C, 1);
    VIEW(shoulder, double, &v, arrays, A_SHOULDER, 'd', 12 * C, 1);
    VIEW(wrist, double, &v, arrays, A_WRIST, 'd', 12 * C, 1);
    VIEW(ext, double, &v, arrays, A_EXT, 'd', 12 * C, 1);
    VIEW(moved, const double, &v, arrays, A_MOVED, 'd', 12 * C, 0);
    VIEW(foot, const double, &v, arrays, A_FOOT, 'd', 12 * C, 0);
    VIEW(planted, const char, &v, arrays, A_PLANTED, '?', 4 * C, 0);
    VIEW(tip_ground, const double, &v, arrays, A_TIP_GROUND, 'd', 4 * C, 0);
    VIEW(drop, double, &v, arrays, A_DROP, 'd', 2 * C, 1);
    VIEW(drop_v, double, &v, arrays, A_DROP_V, 'd', 2 * C, 1);
    VIEW(reach2, const double, &v, arrays, A_REACH2, 'd', 4 * C, 0);
    VIEW(reach_max, const double, &v, arrays, A_REACH_MAX, 'd', 4 * C, 0);
    VIEW(upper, const double, &v, arrays, A_UPPER, 'd', 4 * C, 0);
    VIEW(lengths, const double, &v, arrays, A_LENGTHS, 'd', 16 * C, 0);
    VIEW(girdles, const double, &v, arrays, A_GIRDLES, 'd', 12 * C, 0);
    VIEW(rigid, const char, &v, arrays, A_RIGID, '?', 4 * C, 0);
    VIEW(plane_upper, const double, &v, arrays, A_PLANE_UPPER, 'd', 12 * C, 0);
    VIEW(plane_distal, const double, &v, arrays, A_PLANE_DISTAL, 'd', 12 * C, 0);
    VIEW(plane_leg, const double, &v, arrays, A_PLANE_LEG_W, 'd', 12 * C, 0);
    VIEW(distal, const double, &v, arrays, A_DISTAL, 'd', 4 * C, 0);
    VIEW(planned, const char, &v, arrays, A_PLANNED, '?', 4 * C, 0);
    VIEW(progress, const double, &v, arrays, A_PROGRESS, 'd', 4 * C, 0);
    VIEW(landing, const char, &v, arrays, A_LANDING, '?', 4 * C, 0);
    VIEW(land_u, const double, &v, arrays, A_LAND_U, 'd', 4 * C, 0);
    VIEW(pattern, const int64_t, &v, arrays, A_PATTERN, 'q', C, 0);
    VIEW(down_s, const double, &v, arrays, A_DOWN_S, 'd', 4 * C, 0);
    VIEW(raw_need, double, &v, arrays, A_RAW_NEED, 'd', 4 * C, 1);
    VIEW(elbow, double, &v, arrays, A_ELBOW, 'd', 12 * C, 1);
    VIEW(phalanx, double, &v, arrays, A_PHALANX, 'd', 12 * C, 1);
    VIEW(clamped, char, &v, arrays, A_CLAMPED, '?', 4 * C, 1);
    const Reach R = {body, shoulder, moved, tip_ground, reach_max, upper, distal, plane_upper,
                     plane_distal, plane_leg, progress, land_u, planted, planned, landing,
                     wrist, ext, elbow, phalanx, clamped, C};
    const Girdles G = {root, body, drop, drop_v, raw_need, shoulder, wrist, reach2, progress,
                       down_s, planted, C};
    const Follow F = {shoulder, ext, moved, foot, down_s, progress, planted, pattern, wrist,
                      elbow, phalanx, C};
    Py_BEGIN_ALLOW_THREADS
    legs_after_all(&F, &G, &R, &(const Joints){shoulder, wrist, ext, lengths, rigid, planted, C},
                   girdles, dt, land_at);
    Py_END_ALLOW_THREADS
    views_release(&v);
    Py_RETURN_NONE;
fail:
    views_release(&v);
    return NULL;
}
