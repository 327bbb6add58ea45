/* Stage: the speed control (kernel.h), the twin of engine/drive_step.py's `DriveStep` (the
 * numpy reference) as `Drive.before` and `Drive.after` call it:
 *
 *   drive_before: each heading toward its target (`_turn`), each speed toward its target, its
 *     Froude number and the model's role (`_speeds`, `_detect`), the stride, playback rates and
 *     duty factors (`_rates`), the stop's bookkeeping (`_settle_begins`, `_settle_done`) and each
 *     leg's lead (`_leads`, `_warp_values`, `_landing`);
 *   drive_after: the root at the character's speed, each leg's sweep and its turn with the
 *     ground (`_after_numpy`, `_ground_turn`, `_sweep`, `_turn_tips`, `_turn_planes`,
 *     `_swing_time`).
 *
 * What stays Python is rare and per character: a gait change (`Drive._change_gaits`, through
 * the automata) and a settle's start (`Drive._begin_settle`). drive_before leaves such a
 * character where numpy's step would call them (its `_resume` row: 1 before its rates, 2 before
 * its leads) and returns which were left (bit 1, bit 2); Python does its part and calls again
 * with part 1, then part 2, for those characters only (each character's step depends on its own
 * state only, so the order across characters does not matter).
 *
 * The logarithm and exponential are el_log and el_exp below, engine/elementary.py's operations
 * (numpy's own log, exp and power differ from the C library's in their last bit on AVX-512).
 * Where numpy runs a branch over the whole crowd once any character needs it (a turn, a gait
 * change's incoming layer, a landing leg), this runs it for the characters that need it; for
 * the others numpy adds 0 or multiplies by 1. */
#include "kernel.h"

/* ---- the state (engine/drive_step.py's STATE: the rows of each block, in its order) */

enum { F_SPEED, F_TARGET, F_ACCEL, F_STOP_ACCEL, F_SETTLE_SPEED, F_YAW, F_TARGET_YAW,
       F_TURN_RATE, F_OMEGA, F_STRIDE, F_W, F_FR, F_LOG_FR, F_HIP, F_METRES, F_FROUDE_DEN,
       F_FORE_EXTRA, F_MID, F_ROWS };
enum { M_UP0, M_UP1, M_DOWN0, M_DOWN1, M_LOG_LO, M_SPAN = 7, M_DUTY = 10, M_ROWS = 16 };
enum { G_DRIVEN, G_STANDING, G_STOPPING, G_SETTLING, G_HELD_GAIT, G_HAS, G_SCENE_FIRST = 8,
       G_ROWS = 11 };
enum { I_ROLE, I_NEXT_ROLE, I_MOTION_BEFORE, I_CHANGE_TO, I_CHANGE_ROLE, I_RESUME, I_ROWS };
enum { L_HOLD, L_OWN_RATE, L_LAND_AT, L_YAW_DOWN, L_LEG, L_INV_LEG, L_ROWS };
enum { Y_DUTY, Y_TO_TOUCHDOWN, Y_U, Y_TIP_DOWN, Y_SHIFT_UP, Y_SHIFT_UP_LAST, Y_ROWS };
/* the loops' timing (engine.kernel.DriveKernel, from Drive._tables): per bank frame and leg,
 * the stride's touchdown, span (-1 where the leg has no stride) and duty factor (12 values, a
 * cache line and a half: the row each character gathers; the reciprocals numpy keeps in its
 * tables are divided here, the same bits); per motion its frames, first frame, fps, stride
 * frequency and speed, and per leg 1/max(its stance's sweep, 1e-6), its centre and floor */
enum { T_TD = 0, T_SPAN = 4, T_BL = 8, T_ROW = 12 };
enum { Q_LENGTH, Q_START, Q_FPS, Q_FREQUENCY, Q_SPEED, Q_INV_SWEEP, Q_CENTRE = 9,
       Q_FLOOR = 13, Q_ROW = 17 };
/* leg modes (drive_step.LOCKED, HELD, LANDING) */
enum { LOCKED, HELD, LANDING };

typedef struct {
    const double *frames, *motions;
    Py_ssize_t N, M;
} Tables;

/* Characters are stepped in blocks of BLOCK, phase by phase (before_all, after_all); the
 * sweep's arithmetic one operation over the block at a time (vector instructions). */
enum { BLOCK = 32 };
typedef double blk[BLOCK];
#define EACH for (int j = 0; j < n; j++)

/* One crowd's drive: its blocks and the crowd's arrays it reads and writes. */
typedef struct {
    Py_ssize_t C, K;
    double *fc;
    const double *model;
    char *flags;
    int64_t *ic;
    double *fl;
    char *was_down;
    int64_t *mode;
    double *layers;
    /* the model's constants per body class (n_classes, M_ROWS) and each character's class:
     * the same values as its column of `model` (engine.kernel.DriveKernel), read in their
     * place (a character's class row is shared: the crowd's columns are not streamed) */
    const double *classes;
    const int64_t *klass;
    Py_ssize_t n_classes;
    const int64_t *choices; /* (3, K, C): each role's loops, in order of preference */
    const double *cover;    /* (2, 3, K, C): the Froude numbers each covers */
    /* the crowd's */
    double *heading, *position, *rate, *next_rate, *lead, *next_lead;
    const int64_t *motion, *next_motion;
    const double *phase, *next_phase, *girdles, *blend_from, *blend_to, *size;
    /* the posture's outputs (drive_after) */
    double *velocity, *scalars, *direction, *plane[3], *to_touchdown;
    const char *stance;
    /* the model's stride law, the slowest walk's Froude number and a settle's bound, the
     * sweep's limits, how far ahead a switch of loops looks for a change of role (s) and the
     * Froude number it waits for */
    double stride_a, stride_b, settle_floor, settle_bound, sweep_lo, sweep_hi, switch_ahead,
        switch_floor;
} Drive;

#define FC(S, row, c) (S)->fc[(Py_ssize_t)(row) * (S)->C + (c)]
#define MODEL(S, row, c) (S)->classes[class_of(S, c) * M_ROWS + (row)]
#define FLAG(S, row, c) (S)->flags[(Py_ssize_t)(row) * (S)->C + (c)]
#define IC(S, row, c) (S)->ic[(Py_ssize_t)(row) * (S)->C + (c)]
#define FL(S, row, leg, c) (S)->fl[((Py_ssize_t)(row) * 4 + (leg)) * (S)->C + (c)]
#define LAYER(S, row, k, leg, c) (S)->layers[(((Py_ssize_t)(row) * 2 + (k)) * 4 + (leg)) * (S)->C + (c)]
#define MODE(S, leg, c) (S)->mode[(Py_ssize_t)(leg) * (S)->C + (c)]

INLINE Py_ssize_t class_of(const Drive *S, Py_ssize_t c)
{
    return np_clip_index(S->klass[c], S->n_classes);
}

/* ---- the logarithm and exponential (engine/elementary.py, the same operations) */

#define LN2_HI 6.93147180369123816490e-01
#define LN2_LO 1.90821492927058770002e-10
#define INV_LN2 1.4426950408889634
#define SQRT_HALF 0.7071067811865476
#define EXP_K 2000.0

/* 1 / (2k + 1), k = 0..9, and 1 / n!, n = 0..13, as Python prints them */
static const double LOG_TERMS[10] = {1.0, 0.3333333333333333, 0.2, 0.14285714285714285,
                                     0.1111111111111111, 0.09090909090909091,
                                     0.07692307692307693, 0.06666666666666667,
                                     0.058823529411764705, 0.05263157894736842};
static const double EXP_TERMS[14] = {1.0, 1.0, 0.5, 0.16666666666666666, 0.041666666666666664,
                                     0.008333333333333333, 0.001388888888888889,
                                     0.0001984126984126984, 2.48015873015873e-05,
                                     2.7557319223985893e-06, 2.755731922398589e-07,
                                     2.505210838544172e-08, 2.08767569878681e-09,
                                     1.6059043836821613e-10};

/* Σ terms[i]·x^i by Estrin's scheme (engine/elementary.py's _estrin, n <= 16) */
INLINE double el_series(double x, const double *terms, int n)
{
    double level[8], power = x * 1.0;
    int m = 0;
    for (int i = 0; i < n; i += 2) { /* a + b·x */
        if (i + 1 < n) {
            level[m] = power * terms[i + 1];
            level[m] += terms[i];
        } else {
            level[m] = terms[i];
        }
        m++;
    }
    while (m > 1) {
        power = power * power;
        int k = 0;
        for (int j = 0; j < m; j += 2) {
            if (j + 1 < m) {
                level[j + 1] *= power;
                level[j] += level[j + 1];
            }
            level[k++] = level[j];
        }
        m = k;
    }
    return level[0];
}

/* log x for positive finite x: x = m 2^e, log m by atanh's series */
INLINE double el_log(double x)
{
    int e;
    double m = frexp(x, &e);
    double k = (double)e;
    if (m < SQRT_HALF) {
        m = m + m;
        k = k - 1.0;
    }
    double t = m - 1.0;
    t /= m + 1.0;
    double p = el_series(t * t, LOG_TERMS, 10);
    t += t;
    t *= p;
    double out = k * LN2_LO;
    out += t;
    return out + k * LN2_HI;
}

/* e^y = 2^k e^r, k = rint(y / ln 2) (within ±EXP_K), e^r by Taylor's series */
INLINE double el_exp(double y)
{
    double k = rint(y * INV_LN2);
    k = clip(k, -EXP_K, EXP_K);
    double r = y - k * LN2_HI;
    r -= k * LN2_LO;
    double p = el_series(r, EXP_TERMS, 14);
    return ldexp(p, k == k ? (int)k : 0); /* (a NaN's p is NaN whatever k) */
}

/* ---- before: the heading, the speed, the model's role */

/* Drive._turn for character c */
INLINE void turn_of(Drive *S, Py_ssize_t c, double dt)
{
    Py_ssize_t C = S->C;
    double gap = FC(S, F_TARGET_YAW, c) - FC(S, F_YAW, c);
    /* a standing (or stopped) character keeps its heading until it moves */
    const int still = FLAG(S, G_STANDING, c) || (FLAG(S, G_DRIVEN, c) && FC(S, F_SPEED, c) <= 0.0);
    if (!(fabs(gap) > 1e-12) || still) {
        FC(S, F_OMEGA, c) = 0.0;
        return;
    }
    double step = FC(S, F_TURN_RATE, c) * dt;
    double delta = clip(gap, -step, step);
    FC(S, F_OMEGA, c) = delta / (dt > 1e-9 ? dt : 1e-9);
    double *h = S->heading, mid = FC(S, F_MID, c);
    double qx = AT3(h, 0, 0, 3, c, C) * mid, qz = AT3(h, 2, 0, 3, c, C) * mid;
    double cos_d = cos(delta), sin_d = sin(delta);
    double a = cos_d * qx; /* position += q − R(δ) q */
    a += sin_d * qz;
    AT2(S->position, 0, c, C) += qx - a;
    double b = (-sin_d) * qx;
    b += cos_d * qz;
    AT2(S->position, 2, c, C) += qz - b;
    FC(S, F_YAW, c) += delta;
    double cos_y = cos(FC(S, F_YAW, c)), sin_y = sin(FC(S, F_YAW, c));
    AT3(h, 0, 0, 3, c, C) = cos_y;
    AT3(h, 2, 2, 3, c, C) = cos_y;
    AT3(h, 0, 2, 3, c, C) = sin_y;
    AT3(h, 2, 0, 3, c, C) = -sin_y;
}

/* Drive._speeds for character c; 1 if its Froude number is the one its logarithm and stride
 * were computed from (at the last step): they are not computed again (the same bits) */
INLINE int speed_of(Drive *S, Py_ssize_t c, double dt)
{
    int idle = S->next_motion[c] < 0;
    if (idle && IC(S, I_ROLE, c) != IC(S, I_NEXT_ROLE, c))
        IC(S, I_ROLE, c) = IC(S, I_NEXT_ROLE, c);
    double step = FLAG(S, G_STOPPING, c) ? np_maximum(FC(S, F_ACCEL, c), FC(S, F_STOP_ACCEL, c))
                                         : FC(S, F_ACCEL, c);
    step *= dt;
    double *speed = &FC(S, F_SPEED, c);
    if (FLAG(S, G_DRIVEN, c))
        *speed = *speed + clip(FC(S, F_TARGET, c) - *speed, -step, step);
    if (FLAG(S, G_STOPPING, c) && !FLAG(S, G_SETTLING, c) && !FLAG(S, G_STANDING, c) && !idle)
        *speed = np_maximum(*speed, FC(S, F_SETTLE_SPEED, c));
    double v = *speed * FC(S, F_METRES, c);
    double fr = v * v;
    fr /= FC(S, F_FROUDE_DEN, c);
    if (fr == FC(S, F_FR, c) && FC(S, F_STRIDE, c) > 0.0)
        return 1;
    FC(S, F_FR, c) = fr;
    FC(S, F_LOG_FR, c) = el_log(np_maximum(fr, S->settle_floor));
    return 0;
}

/* np.take(table, (role·times + plus)·C + c, mode="clip") in a table of `rows`·C items (int64
 * arithmetic wraps, as numpy's) */
INLINE Py_ssize_t table_index(int64_t role, Py_ssize_t times, Py_ssize_t plus, Py_ssize_t c,
                              Py_ssize_t C, Py_ssize_t rows)
{
    uint64_t i = ((uint64_t)role * (uint64_t)times + (uint64_t)plus) * (uint64_t)C;
    return np_clip_index((int64_t)(i + (uint64_t)c), rows * C);
}

/* a (role, character) entry of the model's rows from row0 (times 2: its duty ends): its
 * class's; a role out of 0..2 as numpy's clipped index reads the crowd's columns */
INLINE double model_at(const Drive *S, int row0, int64_t role, int times, int plus,
                       Py_ssize_t c)
{
    uint64_t k = (uint64_t)role * (uint64_t)times + (uint64_t)plus;
    if (k < (uint64_t)(3 * times))
        return S->classes[class_of(S, c) * M_ROWS + row0 + (Py_ssize_t)k];
    return S->model[row0 * S->C + table_index(role, times, plus, c, S->C, 3 * times)];
}

/* choice j of `role` for character c, and the Froude numbers it covers */
INLINE int64_t choice(const Drive *S, int64_t role, Py_ssize_t j, Py_ssize_t c)
{
    return S->choices[table_index(role, S->K, j, c, S->C, 3 * S->K)];
}

INLINE double cover_of(const Drive *S, int end, int64_t role, Py_ssize_t j, Py_ssize_t c)
{
    return S->cover[end * 3 * S->K * S->C + table_index(role, S->K, j, c, S->C, 3 * S->K)];
}

INLINE int scene_first(const Drive *S, int64_t role, Py_ssize_t c)
{
    return S->flags[G_SCENE_FIRST * S->C + table_index(role, 1, 0, c, S->C, 3)];
}

/* Drive._best: the loop c plays in `role` at its Froude number (-1: none) */
INLINE int64_t best_of(const Drive *S, int64_t role, Py_ssize_t c)
{
    double fr = FC(S, F_FR, c), best = 0.0;
    int64_t out = -1;
    int first_inside = 0;
    for (Py_ssize_t j = 0; j < S->K; j++) {
        int64_t pick = choice(S, role, j, c);
        double lo = cover_of(S, 0, role, j, c), hi = cover_of(S, 1, role, j, c);
        int inside = pick >= 0 && lo <= fr && fr <= hi;
        if (j == 0)
            first_inside = inside;
        double centre = np_minimum(hi, 1e6); /* |log(max(fr, 1e-9) / max(√(lo·hi'), 1e-12))| */
        centre *= lo;
        centre = np_maximum(sqrt(centre), 1e-12);
        double x = np_maximum(fr, 1e-9);
        x /= centre;
        double gap = isfinite(x) && x != 0.0 ? fabs(el_log(x)) : INFINITY;
        if (pick < 0 || gap != gap)
            gap = INFINITY;
        if (!inside)
            gap += 1e3;
        if (j == 0 || gap < best) {
            best = gap;
            out = pick;
        }
    }
    return scene_first(S, role, c) && first_inside ? choice(S, role, 0, c) : out;
}

/* Drive._switch_loops for character c in its role: the loop it switches to, or -1 */
INLINE int64_t switch_of(const Drive *S, Py_ssize_t c)
{
    int64_t r = IC(S, I_ROLE, c), motion = S->motion[c];
    Py_ssize_t j = 0;
    int playing = 0;
    for (Py_ssize_t k = 0; k < S->K && !playing; k++)
        if (choice(S, r, k, c) == motion) {
            j = k;
            playing = 1;
        }
    double speed = FC(S, F_SPEED, c), fr = FC(S, F_FR, c);
    double step = FC(S, F_ACCEL, c) * S->switch_ahead; /* the Froude number that far ahead */
    double v = clip(FC(S, F_TARGET, c) - speed, -step, step);
    v += speed;
    v *= FC(S, F_METRES, c);
    double ahead = v * v;
    ahead /= FC(S, F_FROUDE_DEN, c);
    int crossing = r < 2 && ahead >= MODEL(S, r >= 1 ? M_UP1 : M_UP0, c);
    crossing |= r > 0 && ahead < MODEL(S, r >= 2 ? M_DOWN1 : M_DOWN0, c);
    int locked = 1;
    for (int leg = 0; leg < 4; leg++)
        locked &= MODE(S, leg, c) == LOCKED;
    if (crossing || !locked || !(fr > S->switch_floor) || !playing)
        return -1;
    double lo = cover_of(S, 0, r, j, c), hi = cover_of(S, 1, r, j, c);
    int out = fr < lo / 1.1 || fr > hi * 1.1;
    int back = j > 0 && scene_first(S, r, c) && cover_of(S, 0, r, 0, c) * 1.1 <= fr
               && cover_of(S, 1, r, 0, c) / 1.1 >= fr; /* the scene's own loop again */
    if (!(out || back))
        return -1;
    int64_t m_new = back ? choice(S, r, 0, c) : best_of(S, r, c);
    return m_new >= 0 && m_new != motion ? m_new : -1;
}

/* Drive._detect for character c: 1 if it changes loop (_change_to, _change_role), which
 * Python does */
INLINE int detect_of(Drive *S, Py_ssize_t c)
{
    IC(S, I_CHANGE_TO, c) = -1;
    IC(S, I_CHANGE_ROLE, c) = -1;
    if (!(FLAG(S, G_DRIVEN, c) && !FLAG(S, G_HELD_GAIT, c) && !FLAG(S, G_STANDING, c)
          && !FLAG(S, G_SETTLING, c) && S->next_motion[c] < 0 && FC(S, F_SPEED, c) > 0.0))
        return 0;
    double fr = FC(S, F_FR, c);
    int64_t next_role = IC(S, I_NEXT_ROLE, c), role = next_role;
    if (role == 0 && fr >= MODEL(S, M_UP0, c))
        role = 1;
    if (role == 1 && fr >= MODEL(S, M_UP1, c) && FLAG(S, G_HAS + 2, c))
        role = 2;
    if (role == 2 && fr < MODEL(S, M_DOWN1, c))
        role = 1;
    if (role == 1 && fr < MODEL(S, M_DOWN0, c) && !FLAG(S, G_STOPPING, c))
        role = 0; /* (a stop halts from a trot) */
    if (role == next_role) {
        IC(S, I_CHANGE_TO, c) = switch_of(S, c);
    } else { /* a new role */
        int64_t m_new = best_of(S, role, c);
        if (m_new >= 0 && m_new == S->motion[c]) { /* the same loop serves both roles */
            IC(S, I_ROLE, c) = role;
            IC(S, I_NEXT_ROLE, c) = role;
        } else if (m_new >= 0) {
            IC(S, I_CHANGE_TO, c) = m_new;
            IC(S, I_CHANGE_ROLE, c) = role;
        }
    }
    return IC(S, I_CHANGE_TO, c) >= 0;
}

/* ---- before: the rates and duty factors */

INLINE const double *motion_row(const Tables *T, int64_t motion)
{
    return T->motions + np_clip_index(motion, T->M) * Q_ROW;
}

/* Drive._model_duty of character c in `role` into layer k's duty factors */
INLINE void model_duty(Drive *S, Py_ssize_t c, int64_t role, int k)
{
    double s = FC(S, F_LOG_FR, c) - model_at(S, M_LOG_LO, role, 1, 0, c);
    s /= model_at(S, M_SPAN, role, 1, 0, c);
    s = clip(s, 0.0, 1.0);
    double d0 = model_at(S, M_DUTY, role, 2, 0, c);
    double hind = model_at(S, M_DUTY, role, 2, 1, c) - d0;
    hind *= s;
    hind += d0;
    double fore = np_minimum(hind + FC(S, F_FORE_EXTRA, c), 0.95);
    LAYER(S, Y_DUTY, k, 0, c) = fore;
    LAYER(S, Y_DUTY, k, 1, c) = fore;
    LAYER(S, Y_DUTY, k, 2, c) = hind;
    LAYER(S, Y_DUTY, k, 3, c) = hind;
}

/* Drive._rates for character c (its stride as at the last step if `same`); 1 if its settle
 * begins (`_settle_begins`), which Python does */
INLINE int rates_of(Drive *S, const Tables *T, Py_ssize_t c, int same)
{
    if (!same) {
        double y = FC(S, F_LOG_FR, c) * S->stride_b;
        double stride = FC(S, F_HIP, c) * S->stride_a;
        stride *= el_exp(y);
        FC(S, F_STRIDE, c) = stride;
    }
    double stride = FC(S, F_STRIDE, c);
    double speed = FC(S, F_SPEED, c);
    double freq = speed / stride;
    if (!(speed > 0.0))
        freq = 0.0;
    int64_t next = S->next_motion[c];
    model_duty(S, c, IC(S, I_ROLE, c), 0);
    model_duty(S, c, IC(S, I_NEXT_ROLE, c), 1);
    int driven = FLAG(S, G_DRIVEN, c), settling = FLAG(S, G_SETTLING, c);
    int standing = FLAG(S, G_STANDING, c);
    if (driven && !standing && !settling) {
        S->rate[c] = freq / motion_row(T, S->motion[c])[Q_FREQUENCY];
        if (next >= 0)
            S->next_rate[c] = freq / motion_row(T, next)[Q_FREQUENCY];
    }
    return driven && FLAG(S, G_STOPPING, c) && !settling && !standing
           && FC(S, F_FR, c) <= S->settle_bound && next < 0;
}

/* ---- before: the stop's end and each leg's lead */

/* Drive._settle_done for character c */
INLINE void settle_done_of(Drive *S, Py_ssize_t c)
{
    int held = 1;
    for (int leg = 0; leg < 4; leg++)
        held &= MODE(S, leg, c) == HELD;
    if (FLAG(S, G_SETTLING, c) && held && FC(S, F_SPEED, c) <= 0.0) {
        FLAG(S, G_SETTLING, c) = 0;
        FLAG(S, G_STANDING, c) = 1;
        FLAG(S, G_STOPPING, c) = 0;
    }
    if (FLAG(S, G_SETTLING, c) || (FLAG(S, G_STANDING, c) && FLAG(S, G_DRIVEN, c)))
        S->rate[c] = 0.0;
}

/* A leg's warp (Drive._warp_values): its lead, the loop's duty factor, the stride's phase and
 * the frames to touchdown. */
typedef struct {
    double lead[4], bl[4], u[4], tt[4];
} Warp;

/* g = s + (a − 1)(s − 3s² + 2s³), in numpy's order (`_swing_cubic`) */
INLINE double swing_cubic(double sw, double a)
{
    double g = sw * 3.0;
    g *= sw;
    g = sw - g;
    double cube = sw * 2.0;
    cube *= sw;
    cube *= sw;
    g += cube;
    g *= a - 1.0;
    return g + sw;
}

/* Drive._warp_values of `motion` at `phase` for the duty factors duty[leg * C] */
INLINE void warp_of(const Tables *T, int64_t motion, double phase, const double *duty,
                    Py_ssize_t C, Warp *W)
{
    const double *mo = motion_row(T, motion);
    double n = mo[Q_LENGTH];
    double frames = np_maximum(phase, 0.0); /* Drive._local */
    double q = floor(frames / n);
    frames -= q * n;
    double f = clip(floor(frames), 0.0, n - 1.0); /* Drive._stride_at */
    int64_t i = (int64_t)((uint64_t)(int64_t)mo[Q_START] + (uint64_t)np_to_int64(f));
    const double *row = T->frames + np_clip_index(i, T->N) * T_ROW;
    for (int leg = 0; leg < 4; leg++) {
        double bm = clip(duty[leg * C], 0.02, 0.98);
        if (!(row[T_SPAN + leg] > 0.0)) { /* no stride: the trunk's timing */
            W->lead[leg] = W->u[leg] = W->tt[leg] = 0.0;
            W->bl[leg] = bm;
            continue;
        }
        double td = row[T_TD + leg], span = row[T_SPAN + leg], bl = row[T_BL + leg];
        double u = frames - td;
        u *= 1.0 / span;
        double inv_bm = 1.0 / bm, one_bm = 1.0 - bm;
        double inv_1mbm = 1.0 / one_bm;
        double a = bl * inv_bm;
        a *= one_bm;
        a *= 1.0 / np_maximum(1.0 - bl, 1e-6);
        a = clip(a, 0.1, 2.9);
        double sw = u - bm;
        sw *= inv_1mbm;
        sw = clip(sw, 0.0, 1.0);
        double ul;
        if (u < bm) {
            ul = u * bl;
            ul *= inv_bm;
        } else {
            ul = (1.0 - bl) * swing_cubic(sw, a);
            ul += bl;
        }
        double lead = ul * span;
        lead += td;
        W->lead[leg] = lead - frames;
        W->bl[leg] = bl;
        W->u[leg] = u;
        W->tt[leg] = (1.0 - u) * span;
    }
}

/* phase + fps[motion]·dt·rate (Drive._advanced) */
INLINE double advanced(const Tables *T, int64_t motion, double phase, double dt, double rate)
{
    double step = motion_row(T, motion)[Q_FPS];
    step *= dt;
    step *= rate;
    return phase + step;
}

INLINE void keep_warp(Drive *S, Py_ssize_t c, int k, const Warp *W)
{
    for (int leg = 0; leg < 4; leg++) {
        LAYER(S, Y_U, k, leg, c) = W->u[leg];
        LAYER(S, Y_TO_TOUCHDOWN, k, leg, c) = W->tt[leg];
    }
}

/* Drive._leads (with `_landing`) for character c */
INLINE void leads_of(Drive *S, const Tables *T, Py_ssize_t c, double dt, double ahead,
                     const Warp *W)
{
    Py_ssize_t C = S->C;
    int d = FLAG(S, G_DRIVEN, c) || FLAG(S, G_STANDING, c);
    int64_t next = S->next_motion[c];
    keep_warp(S, c, 0, W);
    if (next >= 0) { /* the incoming motion's */
        Warp B;
        double at = advanced(T, next, S->next_phase[c], dt, S->next_rate[c]);
        warp_of(T, next, at, &LAYER(S, Y_DUTY, 1, 0, c), C, &B);
        keep_warp(S, c, 1, &B);
        if (d)
            for (int leg = 0; leg < 4; leg++)
                AT2(S->next_lead, leg, c, C) = B.lead[leg];
    }
    int moving = FLAG(S, G_DRIVEN, c) && !FLAG(S, G_STANDING, c) && !FLAG(S, G_SETTLING, c)
                 && FC(S, F_SPEED, c) > 0.0;
    for (int leg = 0; leg < 4; leg++) {
        double *hold = &FL(S, L_HOLD, leg, c);
        int64_t *mode = &MODE(S, leg, c);
        if (*mode == LANDING) { /* its frame moves on at its own pace until it comes down */
            *hold = *hold + FL(S, L_OWN_RATE, leg, c) * dt;
            if (*hold >= FL(S, L_LAND_AT, leg, c)) {
                *hold = FL(S, L_LAND_AT, leg, c);
                *mode = HELD;
            }
        }
        double lead = W->lead[leg];
        double target = lead + ahead; /* the warp's own frame */
        if (*mode != LOCKED) {
            lead = *hold - ahead;
            if (moving && target >= *hold - 1e-9) { /* it lets go */
                *mode = LOCKED;
                lead = target - ahead;
            }
        }
        if (d)
            AT2(S->lead, leg, c, C) = lead;
    }
}

/* The stride table's row character c will gather (warp_block), prefetched ahead of it: at
 * the phase its rate as it is would take it to (a new rate moves it by a frame at most) */
INLINE void prefetch_stride_row(const Drive *S, const Tables *T, Py_ssize_t c, double dt)
{
    const double *mo = motion_row(T, S->motion[c]);
    double f = np_maximum(advanced(T, S->motion[c], S->phase[c], dt, S->rate[c]), 0.0);
    f -= floor(f / mo[Q_LENGTH]) * mo[Q_LENGTH];
    double k = clip(floor(f), 0.0, mo[Q_LENGTH] - 1.0);
    if (!(k == k))
        return;
    int64_t i = (int64_t)mo[Q_START] + (int64_t)k;
    const double *row = T->frames + np_clip_index(i, T->N) * T_ROW;
    __builtin_prefetch(row, 0);
    __builtin_prefetch(row + T_ROW - 1, 0);
}

/* warp_of of every character of a block at the phase its posture will take (its motion's,
 * layer A), one operation over the block at a time: the stride tables gathered first */
INLINE void warp_block(const Drive *S, const Tables *T, Py_ssize_t c0, int n, double dt,
                       double *ahead, Warp *W)
{
    blk frames, td[4], span[4], bl[4];
    EACH {
        Py_ssize_t c = c0 + j;
        const double *mo = motion_row(T, S->motion[c]);
        ahead[j] = advanced(T, S->motion[c], S->phase[c], dt, S->rate[c]);
        double n_ = mo[Q_LENGTH];
        double f = np_maximum(ahead[j], 0.0); /* Drive._local */
        double q = floor(f / n_);
        f -= q * n_;
        frames[j] = f;
        double k = clip(floor(f), 0.0, n_ - 1.0); /* Drive._stride_at */
        int64_t i = (int64_t)((uint64_t)(int64_t)mo[Q_START] + (uint64_t)np_to_int64(k));
        const double *row = T->frames + np_clip_index(i, T->N) * T_ROW;
        for (int leg = 0; leg < 4; leg++)
            td[leg][j] = row[T_TD + leg], span[leg][j] = row[T_SPAN + leg],
            bl[leg][j] = row[T_BL + leg];
    }
    for (int leg = 0; leg < 4; leg++) {
        const double *restrict duty = &LAYER(S, Y_DUTY, 0, leg, c0);
        blk lead, u_, tt_, bl_;
        EACH { /* (warp_of's arithmetic, both branches, the one that applies kept) */
            double bm = clip(duty[j], 0.02, 0.98), b = bl[leg][j];
            double u = frames[j] - td[leg][j];
            u *= 1.0 / span[leg][j];
            double inv_bm = 1.0 / bm, one_bm = 1.0 - bm;
            double inv_1mbm = 1.0 / one_bm;
            double a = b * inv_bm;
            a *= one_bm;
            a *= 1.0 / np_maximum(1.0 - b, 1e-6);
            a = clip(a, 0.1, 2.9);
            double sw = u - bm;
            sw *= inv_1mbm;
            sw = clip(sw, 0.0, 1.0);
            double in_stance = u * b;
            in_stance *= inv_bm;
            double in_swing = (1.0 - b) * swing_cubic(sw, a);
            in_swing += b;
            double ul = u < bm ? in_stance : in_swing;
            double l = ul * span[leg][j];
            l += td[leg][j];
            l -= frames[j];
            int has = span[leg][j] > 0.0;
            lead[j] = has ? l : 0.0;
            u_[j] = has ? u : 0.0;
            tt_[j] = has ? (1.0 - u) * span[leg][j] : 0.0;
            bl_[j] = has ? b : bm;
        }
        EACH {
            W[j].lead[leg] = lead[j], W[j].u[leg] = u_[j];
            W[j].tt[leg] = tt_[j], W[j].bl[leg] = bl_[j];
        }
    }
}

/* Drive.before for the characters of part 0 (all), 1 or 2 (those part 0 left to Python: their
 * _resume row) in blocks of BLOCK, phase by phase (each phase's characters are independent: the
 * processor overlaps their chains); the bits of the characters left (kernel_c/drive.c's
 * header). */
CLONES static int before_all(Drive *S, const Tables *T, double dt, int part)
{
    int left = 0, active = 0;
    Py_ssize_t C = S->C;
    if (part == 0)
        for (Py_ssize_t c = 0; c < C; c++)
            active |= FLAG(S, G_DRIVEN, c) | FLAG(S, G_STANDING, c);
    Rows R = {0};
    if (part == 0 && active && C > 4 * BLOCK) {
        /* (the rows a turn or a stop reads, and the model's columns, are not) */
        rows_add(&R, &FC(S, F_SPEED, 0), F_STOP_ACCEL - F_SPEED, C, 8);
        rows_add(&R, &FC(S, F_YAW, 0), F_TURN_RATE - F_YAW, C, 8);
        rows_add(&R, &FC(S, F_OMEGA, 0), F_W - F_OMEGA, C, 8);
        rows_add(&R, &FC(S, F_FR, 0), F_MID - F_FR, C, 8);
        rows_add(&R, S->klass, 1, C, 8);
        rows_add(&R, S->flags, G_ROWS, C, 1);
        rows_add(&R, S->ic, I_ROWS, C, 8);
        rows_add(&R, S->mode, 4, C, 8); /* (the legs' hold rows: read where one is held) */
        rows_add(&R, S->layers, 3 * 8, C, 8); /* duty, to touchdown, u */
        rows_add(&R, S->motion, 1, C, 8);
        rows_add(&R, S->next_motion, 1, C, 8);
        rows_add(&R, S->phase, 1, C, 8);
        rows_add(&R, S->next_phase, 1, C, 8);
        rows_add(&R, S->rate, 1, C, 8);
        rows_add(&R, S->next_rate, 1, C, 8);
        rows_add(&R, S->lead, 4, C, 8);
        rows_add(&R, S->next_lead, 4, C, 8);
        rows_add(&R, S->choices, 3 * S->K, C, 8); /* (read by role: every role's row) */
        rows_add(&R, S->cover, 6 * S->K, C, 8);
    }
    for (Py_ssize_t c0 = 0; c0 < C; c0 += BLOCK) {
        int n = C - c0 < BLOCK ? (int)(C - c0) : BLOCK;
        char go[BLOCK], same[BLOCK];
        for (int j = 0; j < n; j++) {
            Py_ssize_t c = c0 + j;
            rows_prefetch(&R, c, C); /* (the next block's) */
            if (R.n && c + AHEAD / 2 < C) /* (its phase and rate prefetched half as far) */
                prefetch_stride_row(S, T, c + AHEAD / 2, dt);
            same[j] = 0;
            if (part == 0) {
                turn_of(S, c, dt);
                go[j] = (char)active;
            } else {
                go[j] = IC(S, I_RESUME, c) == part;
            }
        }
        if (part == 0 && active)
            for (int j = 0; j < n; j++) {
                Py_ssize_t c = c0 + j;
                same[j] = (char)speed_of(S, c, dt);
                IC(S, I_RESUME, c) = 0;
                if (detect_of(S, c)) {
                    IC(S, I_RESUME, c) = 1;
                    left |= 1;
                    go[j] = 0;
                }
            }
        if (part <= 1)
            for (int j = 0; j < n; j++)
                if (go[j] && rates_of(S, T, c0 + j, same[j])) {
                    IC(S, I_RESUME, c0 + j) = 2;
                    left |= 2;
                    go[j] = 0;
                }
        int any = 0;
        for (int j = 0; j < n; j++)
            if (go[j]) {
                IC(S, I_RESUME, c0 + j) = 0;
                settle_done_of(S, c0 + j);
                any = 1;
            }
        if (!any)
            continue;
        double ahead[BLOCK];
        Warp W[BLOCK];
        warp_block(S, T, c0, n, dt, ahead, W);
        for (int j = 0; j < n; j++) {
            Py_ssize_t c = c0 + j;
            if (!go[j])
                continue;
            leads_of(S, T, c, dt, ahead[j], &W[j]);
            IC(S, I_MOTION_BEFORE, c) = S->motion[c];
        }
    }
    return left;
}

/* ---- after */

/* Blending's smoothstep weight of a gait change's incoming motion at t (Drive._blend_weight) */
INLINE double blend_weight(const Drive *S, Py_ssize_t c, double t)
{
    double from = S->blend_from[c];
    double w = t - from;
    w /= S->blend_to[c] - from;
    w = clip(w, 0.0, 1.0);
    double smooth = w * -2.0;
    smooth += 3.0;
    w *= w;
    w *= smooth;
    return isfinite(from) && from <= t ? w : 0.0;
}

/* the root at the character's speed (Drive._after_numpy) */
INLINE void root_speed(Drive *S, const Tables *T, Py_ssize_t c, double dt, double w,
                       int64_t incoming)
{
    Py_ssize_t C = S->C;
    double expected = motion_row(T, S->motion[c])[Q_SPEED];
    expected *= 1.0 - w;
    expected *= S->rate[c];
    double b = motion_row(T, incoming)[Q_SPEED];
    b *= w;
    b *= S->next_rate[c];
    expected += b;
    expected *= dt;
    double want = FC(S, F_SPEED, c) * dt;
    want /= S->size[c];
    double scale = want / np_maximum(expected, 1e-12);
    if (!(expected > 1e-12))
        scale = 0.0;
    if (!FLAG(S, G_DRIVEN, c))
        return;
    if (FLAG(S, G_SETTLING, c) || FLAG(S, G_STANDING, c)) {
        AT2(S->velocity, 0, c, C) = want;
        AT2(S->velocity, 2, c, C) = 0.0;
    } else {
        AT2(S->velocity, 0, c, C) *= scale;
        AT2(S->velocity, 2, c, C) *= scale;
    }
}

/* Which legs of a block's characters are down, touched down and lifted in this step
 * (Drive._ground_turn): leg by leg, character j */
typedef struct {
    char down[4][BLOCK], landed[4][BLOCK], lifted[4][BLOCK];
} Down;

/* Drive._ground_turn for the block's characters c0.. c0 + n, one leg at a time (vector
 * loops: each row read, chosen and written back whole) */
INLINE void ground_turn(Drive *S, Py_ssize_t c0, int n, Down *D)
{
    Py_ssize_t C = S->C;
    const double *restrict yaw = &FC(S, F_YAW, c0);
    for (int leg = 0; leg < 4; leg++) {
        const char *restrict stance = &AT2(S->stance, leg, c0, C);
        const int64_t *restrict mode = &MODE(S, leg, c0);
        char *restrict was = &S->was_down[leg * C + c0];
        double *restrict yaw_down = &FL(S, L_YAW_DOWN, leg, c0);
        char before[BLOCK];
        EACH
            before[j] = was[j];
        EACH {
            char down = (stance[j] != 0) | (mode[j] != LOCKED);
            char up = before[j] != 0;
            D->down[leg][j] = down;
            D->landed[leg][j] = down & (up == 0);
            D->lifted[leg][j] = (down == 0) & up;
            before[j] = down;
        }
        EACH
            was[j] = before[j];
        EACH /* (only where one lands: most rows are left clean) */
            if (D->landed[leg][j])
                yaw_down[j] = yaw[j];
    }
}

/* Drive._swing_share of a leg in layer k: its share of its swing done, its swing's time */
INLINE double swing_share(const Drive *S, Py_ssize_t c, int leg, int k, double *swing_s)
{
    double bm = LAYER(S, Y_DUTY, k, leg, c);
    double s = LAYER(S, Y_U, k, leg, c) - bm;
    double one_bm = 1.0 - bm;
    s /= np_maximum(one_bm, 1e-6);
    double stride = FC(S, F_STRIDE, c);
    double freq = FC(S, F_SPEED, c) / np_maximum(stride, 1e-12);
    if (!(stride > 0.0))
        freq = 0.0;
    double swing = one_bm / np_maximum(freq, 1e-12);
    *swing_s = freq > 0.0 ? swing : 0.0;
    return clip(s, 0.0, 1.0);
}

/* Drive._stance_shift and _swing_shift of one leg's tip (3) into shift (x, z) */
INLINE void leg_shift(Drive *S, Py_ssize_t c, int leg, int k, const Down *D, int j,
                      const double tip[3], double shift[2])
{
    Py_ssize_t C = S->C;
    double l = FL(S, L_LEG, leg, c), mid = FC(S, F_MID, c);
    double gx = LEG(S->girdles, 0, leg, c, C), gz = LEG(S->girdles, 2, leg, c, C);
    if (D->down[leg][j]) { /* (R(−a) − I)(p − pivot), p halfway from the touchdown */
        double half = l * 0.5;
        double x = LAYER(S, Y_TIP_DOWN, 0, leg, c) + tip[0];
        x *= half;
        x += gx;
        x -= mid;
        double z = LAYER(S, Y_TIP_DOWN, 1, leg, c) + tip[2];
        z *= half;
        z += gz;
        double minus = -(FC(S, F_YAW, c) - FL(S, L_YAW_DOWN, leg, c));
        double cos_a = cos(minus), sin_a = sin(minus);
        shift[0] = cos_a * x;
        shift[0] += sin_a * z;
        shift[0] -= x;
        shift[0] /= l;
        shift[1] = (-sin_a) * x;
        shift[1] += cos_a * z;
        shift[1] -= z;
        shift[1] /= l;
        return;
    }
    if (D->lifted[leg][j]) /* it takes its last stance shift along */
        for (int i = 0; i < 2; i++)
            LAYER(S, Y_SHIFT_UP, i, leg, c) = LAYER(S, Y_SHIFT_UP_LAST, i, leg, c);
    double swing_s, sw = swing_share(S, c, leg, k, &swing_s);
    double h00 = sw * 2.0; /* (2s − 3)s² + 1 */
    h00 -= 3.0;
    h00 *= sw;
    h00 *= sw;
    h00 += 1.0;
    double h1 = sw - 2.0; /* ((s − 2)s + 1)s + (s − 1)s² */
    h1 *= sw;
    h1 += 1.0;
    h1 *= sw;
    double h11 = sw - 1.0;
    h11 *= sw;
    h11 *= sw;
    h1 += h11;
    double rate = FC(S, F_OMEGA, c) * swing_s;
    rate /= l;
    double rx = l * tip[0];
    rx += gx;
    rx -= mid;
    double rz = l * tip[2];
    rz += gz;
    double slope[2] = {(-rz) * rate, rx * rate};
    for (int i = 0; i < 2; i++) {
        shift[i] = h00 * LAYER(S, Y_SHIFT_UP, i, leg, c);
        shift[i] += h1 * slope[i];
    }
}

/* Drive._turn_tips for character c's tips (leg, component), layer k's timing; whether it
 * turned them */
INLINE int turn_tips(Drive *S, Py_ssize_t c, int k, const Down *D, int j, double tip[4][3])
{
    int turned = FC(S, F_OMEGA, c) != 0.0;
    for (int leg = 0; leg < 4; leg++) {
        if (D->landed[leg][j]) {
            LAYER(S, Y_TIP_DOWN, 0, leg, c) = tip[leg][0];
            LAYER(S, Y_TIP_DOWN, 1, leg, c) = tip[leg][2];
        }
        turned |= FC(S, F_YAW, c) - FL(S, L_YAW_DOWN, leg, c) != 0.0;
        turned |= LAYER(S, Y_SHIFT_UP, 0, leg, c) != 0.0;
        turned |= LAYER(S, Y_SHIFT_UP, 1, leg, c) != 0.0;
    }
    if (!turned)
        return 0;
    for (int leg = 0; leg < 4; leg++) {
        double shift[2];
        leg_shift(S, c, leg, k, D, j, tip[leg], shift);
        for (int i = 0; i < 2; i++)
            LAYER(S, Y_SHIFT_UP_LAST, i, leg, c) = shift[i];
        tip[leg][0] += shift[0];
        tip[leg][2] += shift[1];
    }
    return 1;
}

/* One of a leg's half-planes (v0, v1, v2: its components, n characters) turned about the
 * axis by the angle of sine sin_t and cosine cos_t where `turned` (Rodrigues' formula:
 * v·cos + (axis × v)·sin + axis·along·(1 − cos)); a loop of its own, so that it is a vector
 * loop (no pointer it writes is read through another) */
INLINE void turn_plane(double *restrict v0, double *restrict v1, double *restrict v2, int n,
                       const blk axis[3], const double *sin_t, const double *cos_t,
                       const double *one_cos, const double *turned)
{
    blk v[3], r[3];
    EACH
        v[0][j] = v0[j], v[1][j] = v1[j], v[2][j] = v2[j];
    EACH {
        double k0 = axis[0][j], k1 = axis[1][j], k2 = axis[2][j];
        double x = v[0][j], y = v[1][j], z = v[2][j];
        double along = k0 * x;
        along += k1 * y;
        along += k2 * z;
        double side[3] = {k1 * z - k2 * y, k2 * x - k0 * z, k0 * y - k1 * x};
        for (int i = 0; i < 3; i++) {
            double q = v[i][j] * cos_t[j];
            q += side[i] * sin_t[j];
            double a = axis[i][j] * along;
            a *= one_cos[j];
            r[i][j] = turned[j] != 0.0 ? q + a : v[i][j];
        }
    }
    EACH
        v0[j] = r[0][j], v1[j] = r[1][j], v2[j] = r[2][j];
}

/* The rest of Drive._sweep for one leg of a block's characters, one operation at a time
 * (vector instructions): the tip's length and direction (where d and |tip| > 1e-12), its
 * half-planes turned with it (`_turn_planes`, where the turn is over 1e-12), its upper and
 * distal sides scaled alike. Every lane computed, kept where it applies. */
INLINE void sweep_leg(Drive *S, Py_ssize_t c0, int n, int leg, blk tip[3][4],
                      blk before[3][4], const double *was, const double *d)
{
    Py_ssize_t C = S->C;
    blk length, ok, sin_t, cos_t, one_cos, axis[3], after[3];
    EACH {
        double t0 = tip[0][leg][j], t1 = tip[1][leg][j], t2 = tip[2][leg][j];
        double l = t0 * t0;
        l += t1 * t1;
        l += t2 * t2;
        length[j] = sqrt(l);
        ok[j] = d[j] != 0.0 && length[j] > 1e-12 ? 1.0 : 0.0;
        double inv = 1.0 / np_maximum(length[j], 1e-12);
        after[0][j] = t0 * inv, after[1][j] = t1 * inv, after[2][j] = t2 * inv;
    }
    EACH { /* axis = before × after (cross3's order), its norm, before · after */
        double b0 = before[0][leg][j], b1 = before[1][leg][j], b2 = before[2][leg][j];
        double a0 = after[0][j], a1 = after[1][j], a2 = after[2][j];
        double x = b1 * a2 - b2 * a1, y = b2 * a0 - b0 * a2, z = b0 * a1 - b1 * a0;
        double s2 = x * x;
        s2 += y * y;
        s2 += z * z;
        sin_t[j] = sqrt(s2);
        double c2 = b0 * a0;
        c2 += b1 * a1;
        c2 += b2 * a2;
        cos_t[j] = c2;
        one_cos[j] = 1.0 - c2;
        double inv = 1.0 / np_maximum(sin_t[j], 1e-300);
        axis[0][j] = x * inv, axis[1][j] = y * inv, axis[2][j] = z * inv;
    }
    blk turned;
    EACH
        turned[j] = (ok[j] != 0.0) & (sin_t[j] > 1e-12) ? 1.0 : 0.0;
    for (int p = 0; p < 3; p++)
        turn_plane(&LEG(S->plane[p], 0, leg, c0, C), &LEG(S->plane[p], 1, leg, c0, C),
                   &LEG(S->plane[p], 2, leg, c0, C), n, axis, sin_t, cos_t, one_cos, turned);
    double *restrict s0 = &LEG(S->scalars, 0, leg, c0, C), *restrict s1 = &LEG(S->scalars, 1,
                                                                               leg, c0, C);
    double *restrict s2 = &LEG(S->scalars, 2, leg, c0, C);
    double *restrict e0 = &LEG(S->direction, 0, leg, c0, C);
    double *restrict e1 = &LEG(S->direction, 1, leg, c0, C);
    double *restrict e2 = &LEG(S->direction, 2, leg, c0, C);
    blk side[3], dir[3]; /* (read, chosen and written back whole: vector loops) */
    EACH
        side[0][j] = s0[j], side[1][j] = s1[j], side[2][j] = s2[j];
    EACH
        dir[0][j] = e0[j], dir[1][j] = e1[j], dir[2][j] = e2[j];
    EACH { /* the leg's triangle keeps its shape: its upper and distal sides scale alike */
        double ratio = length[j] / np_maximum(was[j], 1e-12);
        double u = np_minimum(side[0][j] * ratio, 1.0), d = np_minimum(side[1][j] * ratio, 1.0);
        int keep = ok[j] != 0.0;
        side[0][j] = keep ? u : side[0][j];
        side[1][j] = keep ? d : side[1][j];
        side[2][j] = keep ? length[j] : side[2][j];
        for (int i = 0; i < 3; i++)
            dir[i][j] = keep ? after[i][j] : dir[i][j];
    }
    EACH
        s0[j] = side[0][j], s1[j] = side[1][j], s2[j] = side[2][j];
    EACH
        e0[j] = dir[0][j], e1[j] = dir[1][j], e2[j] = dir[2][j];
}

/* Drive._sweep (with `_sweep_factors`) for the block's characters c0.. c0 + n */
INLINE void sweep(Drive *S, const Tables *T, Py_ssize_t c0, int n, const double *w,
                  const int64_t *incoming, const Down *D)
{
    Py_ssize_t C = S->C;
    blk one_w, stride, d;
    blk isw[2][4], centre[2][4], floor_[2][4]; /* the motions' tables, layers A and B */
    EACH {
        Py_ssize_t c = c0 + j;
        const double *ma = motion_row(T, S->motion[c]), *mb = motion_row(T, incoming[j]);
        for (int leg = 0; leg < 4; leg++) {
            isw[0][leg][j] = ma[Q_INV_SWEEP + leg], isw[1][leg][j] = mb[Q_INV_SWEEP + leg];
            centre[0][leg][j] = ma[Q_CENTRE + leg], centre[1][leg][j] = mb[Q_CENTRE + leg];
            floor_[0][leg][j] = ma[Q_FLOOR + leg], floor_[1][leg][j] = mb[Q_FLOOR + leg];
        }
        one_w[j] = 1.0 - w[j];
        stride[j] = FC(S, F_STRIDE, c);
        d[j] = FLAG(S, G_DRIVEN, c) || FLAG(S, G_STANDING, c) ? 1.0 : 0.0;
    }
    blk tip[3][4], before[3][4], was[4];
    for (int leg = 0; leg < 4; leg++) {
        const double *restrict duty_a = &LAYER(S, Y_DUTY, 0, leg, c0);
        const double *restrict duty_b = &LAYER(S, Y_DUTY, 1, leg, c0);
        const double *restrict inv_leg = &FL(S, L_INV_LEG, leg, c0);
        const double *restrict s2 = &LEG(S->scalars, 2, leg, c0, C);
        EACH {
            double want_a = stride[j] * duty_a[j]; /* λ·β / leg / the loop's own */
            want_a *= inv_leg[j];
            want_a *= isw[0][leg][j];
            double want_b = stride[j] * duty_b[j];
            want_b *= inv_leg[j];
            want_b *= isw[1][leg][j];
            double k = clip(one_w[j] * want_a + w[j] * want_b, S->sweep_lo, S->sweep_hi);
            double mid = one_w[j] * centre[0][leg][j];
            mid += w[j] * centre[1][leg][j];
            double low = one_w[j] * floor_[0][leg][j];
            low += w[j] * floor_[1][leg][j];
            was[leg][j] = s2[j];
            for (int i = 0; i < 3; i++) {
                before[i][leg][j] = LEG(S->direction, i, leg, c0 + j, C);
                tip[i][leg][j] = was[leg][j] * before[i][leg][j];
            }
            double x = tip[0][leg][j] - mid; /* mid + k (x − mid), low + max(k, 1)(y − low) */
            x *= k;
            tip[0][leg][j] = x + mid;
            double y = tip[1][leg][j] - low;
            y *= np_maximum(k, 1.0);
            tip[1][leg][j] = y + low;
        }
    }
    EACH { /* a character turning with the ground (rare: one at a time) */
        double t[4][3];
        for (int leg = 0; leg < 4; leg++)
            for (int i = 0; i < 3; i++)
                t[leg][i] = tip[i][leg][j];
        if (turn_tips(S, c0 + j, w[j] > 0.0, D, j, t))
            for (int leg = 0; leg < 4; leg++)
                for (int i = 0; i < 3; i++)
                    tip[i][leg][j] = t[leg][i];
    }
    for (int leg = 0; leg < 4; leg++)
        sweep_leg(S, c0, n, leg, tip, before, was[leg], d);
}

/* Drive.after for the n <= BLOCK characters from c0 */
INLINE void after_block(Drive *S, const Tables *T, Py_ssize_t c0, int n, double t, double dt,
                        const Rows *R)
{
    Py_ssize_t C = S->C;
    double w[BLOCK];
    int64_t incoming[BLOCK];
    Down D;
    for (int j = 0; j < n; j++) {
        Py_ssize_t c = c0 + j;
        if (R != NULL)
            rows_prefetch(R, c, C);
        if (S->motion[c] != IC(S, I_MOTION_BEFORE, c)) /* a change ended: its timing's */
            for (int leg = 0; leg < 4; leg++) {
                LAYER(S, Y_DUTY, 0, leg, c) = LAYER(S, Y_DUTY, 1, leg, c);
                LAYER(S, Y_TO_TOUCHDOWN, 0, leg, c) = LAYER(S, Y_TO_TOUCHDOWN, 1, leg, c);
            }
        w[j] = FC(S, F_W, c) = blend_weight(S, c, t);
        incoming[j] = S->next_motion[c] > 0 ? S->next_motion[c] : 0;
        root_speed(S, T, c, dt, w[j], incoming[j]);
    }
    ground_turn(S, c0, n, &D);
    sweep(S, T, c0, n, w, incoming, &D);
    for (int leg = 0; leg < 4; leg++) { /* a driven swinging leg's frames to touchdown, the
                                           model's (vector loops, as ground_turn's) */
        const char *restrict stance = &AT2(S->stance, leg, c0, C);
        const char *restrict driven = &FLAG(S, G_DRIVEN, c0);
        const int64_t *restrict mode = &MODE(S, leg, c0);
        const double *restrict ya = &LAYER(S, Y_TO_TOUCHDOWN, 0, leg, c0);
        const double *restrict yb = &LAYER(S, Y_TO_TOUCHDOWN, 1, leg, c0);
        double *restrict to_touchdown = &AT2(S->to_touchdown, leg, c0, C);
        blk tt;
        EACH
            tt[j] = to_touchdown[j];
        EACH {
            double model = w[j] > 0.0 ? yb[j] : ya[j];
            int on = (driven[j] != 0) & (stance[j] == 0) & (mode[j] == LOCKED);
            tt[j] = on ? model : tt[j];
        }
        EACH
            to_touchdown[j] = tt[j];
    }
}

/* whether any character is driven or standing (else Drive.after leaves every one as it is) */
static int after_active(const Drive *S)
{
    int active = 0;
    for (Py_ssize_t c = 0; c < S->C; c++)
        active |= FLAG(S, G_DRIVEN, c) | FLAG(S, G_STANDING, c);
    return active;
}

/* the rows after_block reads and writes (those a turn alone reads left to the hardware) */
static void after_rows(const Drive *S, Rows *R, int outputs)
{
    Py_ssize_t C = S->C;
    rows_add(R, &FC(S, F_SPEED, 0), 1, C, 8);
    rows_add(R, &FC(S, F_YAW, 0), 1, C, 8);
    rows_add(R, &FC(S, F_OMEGA, 0), F_FR - F_OMEGA, C, 8); /* ω, stride, w */
    rows_add(R, S->flags, G_ROWS, C, 1);
    rows_add(R, &IC(S, I_MOTION_BEFORE, 0), 1, C, 8);
    rows_add(R, &FL(S, L_YAW_DOWN, 0, 0), 4, C, 8); /* yaw at touchdown */
    rows_add(R, &FL(S, L_INV_LEG, 0, 0), 4, C, 8);
    rows_add(R, S->was_down, 4, C, 1);
    rows_add(R, S->mode, 4, C, 8);
    rows_add(R, &LAYER(S, Y_DUTY, 0, 0, 0), 16, C, 8); /* duty, to touchdown */
    rows_add(R, &LAYER(S, Y_SHIFT_UP, 0, 0, 0), 8, C, 8);
    rows_add(R, S->size, 1, C, 8);
    if (!outputs) /* (fused into the posture's pass: the crowd's and the posture's are its) */
        return;
    rows_add(R, S->motion, 1, C, 8);
    rows_add(R, S->next_motion, 1, C, 8);
    rows_add(R, S->blend_from, 1, C, 8);
    rows_add(R, S->blend_to, 1, C, 8);
    rows_add(R, S->rate, 1, C, 8);
    rows_add(R, S->next_rate, 1, C, 8);
    rows_add(R, &AT2(S->velocity, 0, 0, C), 1, C, 8); /* (x and z) */
    rows_add(R, &AT2(S->velocity, 2, 0, C), 1, C, 8);
    rows_add(R, S->scalars, 12, C, 8);
    rows_add(R, S->direction, 12, C, 8);
    for (int p = 0; p < 3; p++)
        rows_add(R, S->plane[p], 12, C, 8);
    rows_add(R, S->to_touchdown, 4, C, 8);
    rows_add(R, S->stance, 4, C, 1);
}

/* Drive.after for every character */
CLONES static void after_all(Drive *S, const Tables *T, double t, double dt)
{
    Py_ssize_t C = S->C;
    if (!after_active(S))
        return;
    Rows R = {0};
    if (C > 4 * BLOCK)
        after_rows(S, &R, 1);
    for (Py_ssize_t c0 = 0; c0 < C; c0 += BLOCK) /* (as before_all: phase by phase) */
        after_block(S, T, c0, C - c0 < BLOCK ? (int)(C - c0) : BLOCK, t, dt, &R);
}

/* ---- drive_after fused into the posture's pass (kernel.h's DriveAfter): each tile of
 * characters the posture has written is swept while its outputs are in the cache (each
 * character's after depends on its own posture only: the same bits as the two passes) */

struct DriveAfter {
    Drive S;
    Tables T;
    Views V;
    Rows R;
    int active;
};

static int after_views(Views *V, PyObject *arrays, Drive *S, Tables *T);

int drive_after_with(PyObject *arrays, PyObject *binding, Py_ssize_t C,
                     void (*pass)(DriveAfter *, void *), void *context)
{
    DriveAfter D; /* (on the stack: Views' buffers are ~8 kB, cleared as views_init does) */
    D.S = (Drive){0};
    D.T = (Tables){0};
    D.R.n = D.R.n_bytes = 0;
    views_init(&D.V, "drive_after");
    if (!PyTuple_Check(arrays)) {
        PyErr_SetString(PyExc_TypeError, "engine kernel posture: the drive's arrays are a "
                        "tuple");
        return 0;
    }
    int ok = views_bind(&D.V, binding) && after_views(&D.V, arrays, &D.S, &D.T);
    if (ok && D.S.C != C) {
        PyErr_SetString(PyExc_ValueError, "engine kernel posture: the drive's crowd is not "
                        "the posture's");
        ok = 0;
    }
    if (ok) {
        D.active = after_active(&D.S);
        if (C > 4 * BLOCK)
            after_rows(&D.S, &D.R, 0);
        pass(&D, context);
    }
    views_release(&D.V);
    return ok;
}

CLONES void drive_after_run(DriveAfter *D, Py_ssize_t c0, Py_ssize_t n, double t, double dt)
{
    if (!D->active)
        return;
    for (Py_ssize_t c = c0; c < c0 + n; c += BLOCK)
        after_block(&D->S, &D->T, c, c0 + n - c < BLOCK ? (int)(c0 + n - c) : BLOCK, t, dt,
                    NULL);
}

void drive_after_prefetch(const DriveAfter *D, Py_ssize_t c)
{
    if (D->active)
        rows_prefetch(&D->R, c, D->S.C);
}

/* ---- from Python */

/* Both stages' first array (engine.kernel.DriveKernel.setup, 13 float64): C, N, M, K, the
 * model's stride law (a, b), the slowest walk's Froude number and a settle's bound, the
 * sweep's limits, a switch's look ahead (s) and Froude floor, the number of body classes; 0
 * with a Python error set */
enum { SETUP_ITEMS = 13 };

static int setup_of(Views *V, PyObject *arrays, Py_ssize_t n_arrays, Drive *S, Tables *T)
{
    if (PyTuple_GET_SIZE(arrays) != n_arrays) {
        PyErr_Format(PyExc_ValueError, "engine kernel %s: %zd arrays expected", V->stage,
                     n_arrays);
        return 0;
    }
    const double *v = view(V, arrays, 0, 'd', SETUP_ITEMS, 0);
    if (v == NULL)
        return 0;
    Py_ssize_t sizes[4];
    for (int i = 0; i < 4; i++) {
        if (!(v[i] >= (i == 0 ? 0.0 : 1.0) && v[i] <= 1e12 && v[i] == floor(v[i]))) {
            PyErr_Format(PyExc_ValueError, "engine kernel %s: sizes C >= 0 and N, M, K >= 1 "
                         "expected", V->stage);
            return 0;
        }
        sizes[i] = (Py_ssize_t)v[i];
    }
    S->C = sizes[0], T->N = sizes[1], T->M = sizes[2], S->K = sizes[3];
    if (!sizes_ok(V->stage, S->C, 1) || !sizes_ok(V->stage, T->N, 1)
        || !sizes_ok(V->stage, T->M, 1) || !sizes_ok(V->stage, S->K, S->C))
        return 0; /* (6 K C items: 1e12 x 1e12 would wrap) */
    S->stride_a = v[4], S->stride_b = v[5], S->settle_floor = v[6], S->settle_bound = v[7];
    S->sweep_lo = v[8], S->sweep_hi = v[9], S->switch_ahead = v[10], S->switch_floor = v[11];
    if (!(v[12] >= 1.0 && v[12] <= (double)sizes[0] + 1.0 && v[12] == floor(v[12]))) {
        PyErr_Format(PyExc_ValueError, "engine kernel %s: 1 to C + 1 body classes expected",
                     V->stage);
        return 0;
    }
    S->n_classes = (Py_ssize_t)v[12];
    return 1;
}

/* drive_before(arrays, t, dt, part[, binding]) -> the characters left to Python (bit 1: a
 * gait change, bit 2: a settle's start): arrays = (setup (13), frames (N, 12), motions (M, 17),
 * fc (18, C), model (16, C),
 * flags (11, C) bool, ic (6, C) int64, fl (6, 4, C), mode (4, C) int64, layers (6, 2, 4, C),
 * heading (3, 3, C), position (3, C), motion, next_motion (C) int64, phase, next_phase, rate,
 * next_rate (C), lead, next_lead (4, C), choices (3, K, C) int64, cover (2, 3, K, C), the model's rows per body class
 * (n_classes, 16), each character's class (C) int64) */
PyObject *k_drive_before(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *binding = NULL;
    double t, dt;
    int part = 0;
    Drive S = {0};
    Tables T = {0};
    if (!PyArg_ParseTuple(args, "O!ddi|O", &PyTuple_Type, &arrays, &t, &dt, &part, &binding))
        return NULL;
    if (part < 0 || part > 2) {
        PyErr_SetString(PyExc_ValueError, "engine kernel drive_before: a part 0, 1 or 2 "
                        "expected");
        return NULL;
    }
    Views V;
    views_init(&V, "drive_before");
    int ok = views_bind(&V, binding) && setup_of(&V, arrays, 24, &S, &T);
    Py_ssize_t C = S.C;
    ok = ok
        && (T.frames = view(&V, arrays, 1, 'd', T.N * T_ROW, 0))
        && (T.motions = view(&V, arrays, 2, 'd', T.M * Q_ROW, 0))
        && (S.fc = view(&V, arrays, 3, 'd', F_ROWS * C, 1))
        && (S.model = view(&V, arrays, 4, 'd', M_ROWS * C, 0))
        && (S.flags = view(&V, arrays, 5, '?', G_ROWS * C, 1))
        && (S.ic = view(&V, arrays, 6, 'q', I_ROWS * C, 1))
        && (S.fl = view(&V, arrays, 7, 'd', L_ROWS * 4 * C, 1))
        && (S.mode = view(&V, arrays, 8, 'q', 4 * C, 1))
        && (S.layers = view(&V, arrays, 9, 'd', Y_ROWS * 8 * C, 1))
        && (S.heading = view(&V, arrays, 10, 'd', 9 * C, 1))
        && (S.position = view(&V, arrays, 11, 'd', 3 * C, 1))
        && (S.motion = view(&V, arrays, 12, 'q', C, 0))
        && (S.next_motion = view(&V, arrays, 13, 'q', C, 0))
        && (S.phase = view(&V, arrays, 14, 'd', C, 0))
        && (S.next_phase = view(&V, arrays, 15, 'd', C, 0))
        && (S.rate = view(&V, arrays, 16, 'd', C, 1))
        && (S.next_rate = view(&V, arrays, 17, 'd', C, 1))
        && (S.lead = view(&V, arrays, 18, 'd', 4 * C, 1))
        && (S.next_lead = view(&V, arrays, 19, 'd', 4 * C, 1))
        && (S.choices = view(&V, arrays, 20, 'q', 3 * S.K * C, 0))
        && (S.cover = view(&V, arrays, 21, 'd', 6 * S.K * C, 0))
        && (S.classes = view(&V, arrays, 22, 'd', S.n_classes * M_ROWS, 0))
        && (S.klass = view(&V, arrays, 23, 'q', C, 0));
    int left = 0;
    if (ok) {
        Py_BEGIN_ALLOW_THREADS
        left = before_all(&S, &T, dt, part);
        Py_END_ALLOW_THREADS
    }
    views_release(&V);
    if (!ok)
        return NULL;
    return PyLong_FromLong(left);
}

/* drive_after(arrays, t, dt[, binding]): arrays = (setup (13), frames (N, 12), motions
 * (M, 17), fc (18, C), flags (11, C) bool, ic (6, C) int64,
 * fl (6, 4, C), was_down (4, C) bool, mode (4, C) int64, layers (6, 2, 4, C), girdles (3, 4, C),
 * motion, next_motion (C) int64, blend_from, blend_to, rate, next_rate, size (C), velocity
 * (3, C), leg_scalars, leg_direction, plane_leg, plane_upper, plane_distal (3, 4, C),
 * to_touchdown (4, C), stance (4, C) bool) */
static int after_views(Views *V, PyObject *arrays, Drive *S, Tables *T)
{
    int ok = setup_of(V, arrays, 26, S, T);
    Py_ssize_t C = S->C;
    return ok
        && (T->frames = view(V, arrays, 1, 'd', T->N * T_ROW, 0))
        && (T->motions = view(V, arrays, 2, 'd', T->M * Q_ROW, 0))
        && (S->fc = view(V, arrays, 3, 'd', F_ROWS * C, 1))
        && (S->flags = view(V, arrays, 4, '?', G_ROWS * C, 1))
        && (S->ic = view(V, arrays, 5, 'q', I_ROWS * C, 1))
        && (S->fl = view(V, arrays, 6, 'd', L_ROWS * 4 * C, 1))
        && (S->was_down = view(V, arrays, 7, '?', 4 * C, 1))
        && (S->mode = view(V, arrays, 8, 'q', 4 * C, 0))
        && (S->layers = view(V, arrays, 9, 'd', Y_ROWS * 8 * C, 1))
        && (S->girdles = view(V, arrays, 10, 'd', 12 * C, 0))
        && (S->motion = view(V, arrays, 11, 'q', C, 0))
        && (S->next_motion = view(V, arrays, 12, 'q', C, 0))
        && (S->blend_from = view(V, arrays, 13, 'd', C, 0))
        && (S->blend_to = view(V, arrays, 14, 'd', C, 0))
        && (S->rate = view(V, arrays, 15, 'd', C, 0))
        && (S->next_rate = view(V, arrays, 16, 'd', C, 0))
        && (S->size = view(V, arrays, 17, 'd', C, 0))
        && (S->velocity = view(V, arrays, 18, 'd', 3 * C, 1))
        && (S->scalars = view(V, arrays, 19, 'd', 12 * C, 1))
        && (S->direction = view(V, arrays, 20, 'd', 12 * C, 1))
        && (S->plane[0] = view(V, arrays, 21, 'd', 12 * C, 1))
        && (S->plane[1] = view(V, arrays, 22, 'd', 12 * C, 1))
        && (S->plane[2] = view(V, arrays, 23, 'd', 12 * C, 1))
        && (S->to_touchdown = view(V, arrays, 24, 'd', 4 * C, 1))
        && (S->stance = view(V, arrays, 25, '?', 4 * C, 0));
}

PyObject *k_drive_after(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *binding = NULL;
    double t, dt;
    Drive S = {0};
    Tables T = {0};
    if (!PyArg_ParseTuple(args, "O!dd|O", &PyTuple_Type, &arrays, &t, &dt, &binding))
        return NULL;
    Views V;
    views_init(&V, "drive_after");
    int ok = views_bind(&V, binding) && after_views(&V, arrays, &S, &T);
    if (ok) {
        Py_BEGIN_ALLOW_THREADS
        after_all(&S, &T, t, dt);
        Py_END_ALLOW_THREADS
    }
    views_release(&V);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

/* elementary(x, out, which): out = log x (which 0) or e^x (1), el_log's and el_exp's
 * operations (engine/elementary.py's twin; for its test) */
PyObject *k_elementary(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays;
    int which;
    if (!PyArg_ParseTuple(args, "O!i", &PyTuple_Type, &arrays, &which))
        return NULL;
    Py_ssize_t n = length_of(arrays, 0);
    if (n < 0 || PyTuple_GET_SIZE(arrays) != 2 || which < 0 || which > 1) {
        if (!PyErr_Occurred())
            PyErr_SetString(PyExc_ValueError, "engine kernel elementary: (x, out) and 0 (log) "
                            "or 1 (exp) expected");
        return NULL;
    }
    Views V;
    views_init(&V, "elementary");
    const double *x;
    double *out;
    int ok = (x = view(&V, arrays, 0, 'd', n, 0)) && (out = view(&V, arrays, 1, 'd', n, 1));
    if (ok)
        for (Py_ssize_t i = 0; i < n; i++)
            out[i] = which == 0 ? el_log(x[i]) : el_exp(x[i]);
    views_release(&V);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}
