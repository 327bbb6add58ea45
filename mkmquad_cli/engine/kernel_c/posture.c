/* Stage: the normalized posture (kernel.h), the twin of `Crowd._posture` with what it calls:
 * engine/sampling.py (`_frames`, `_lerp`, `_root_and_frames`, `_sample`, `_advance`) and
 * engine/blending.py (`_blend_gait_change`, `_blend_actions`, `_plane_heights`,
 * `_coherence`).
 *
 * The bank is read frame-major (`engine.kernel.posture_bank` packs it once per crowd): one
 * frame's channels are one row, so a character's sample reads two adjacent rows instead of
 * ~80 strided columns. The blend weights Φ are computed by Python (`Crowd._action_weights`,
 * only after a command) and passed in.
 *
 * Where numpy runs a branch over the whole crowd once any character needs it (a gait change,
 * an action), this runs it for the characters that need it only: for the others numpy's
 * branch multiplies by 1 and adds products by 0, which keeps every value (only the sign of an
 * exact zero may differ).
 */
#include "kernel.h"

/* The character loop is one function (everything below inlined into it), built twice: for
 * AVX2 (floor in one instruction, wider vectors; no FMA: -ffp-contract=off) and for any x86-64,
 * picked at load time (kernel.h's INLINE, CLONES). The same operations either way, so the
 * same bits. */

/* A bank frame's row (engine.kernel.posture_bank): root, body (3x3, row-major), then leg by
 * leg its channels (engine.bank._LEG_CHANNELS, each 3 components), frames to touchdown and
 * support (0 or 1): a leg sampled at a frame of its own (a driven character's leading legs)
 * reads 20 adjacent values of each of its two rows, not 20 among the other legs' 60. */
enum { F_ROOT = 0, F_BODY = 3, F_LEGS = 12, LEG_ROW = 20, L_TT = 18, L_SUPPORT = 19,
       F_ROW = 92 };
/* A motion's row: frames (as a float), first frame, fps, displacement per cycle, ground. */
enum { M_LENGTH = 0, M_START = 1, M_FPS = 2, M_DISP = 3, M_GROUND = 6, M_ROW = 7 };
/* The output rows (C each; engine.kernel.posture_outputs): velocity, height, body, legs,
 * to_touchdown, the body's stance levels (engine/stance.py: 2 girdles, 4 feet). */
enum { O_VELOCITY = 0, O_HEIGHT = 3, O_BODY = 4, O_LEGS = 13, O_TT = 85, O_LEVEL = 89,
       O_ROWS = 95 };
/* stance levels per motion and character (Crowd.stance_table's rows) */
enum { LEVELS = 6 };
/* leg channels: 6 of 3 x 4; the plane channels are the 3rd to 5th */
enum { LEG_VALUES = 72, PLANE0 = 2, PARTS = 5 };
/* a sample's legs leg by leg as the bank's rows hold them (LEG_ROW each: the 18 channel values
 * (channel, component), then two unused); the outputs are (channel, component, leg) */
#define LV(legs, k, leg) (legs)[(leg) * LEG_ROW + (k)]

typedef struct {
    const double *frames, *motions;
    Py_ssize_t n_frames, n_motions;
} Bank;

/* Where a character's motion sample falls: two bank rows, the weight of the second, cycles. */
typedef struct {
    const double *a, *b;
    double w, one_minus_w, cycles;
    const double *motion; /* its motion's row */
} Frames;

/* A sample of one motion for one character (`Sampling._sample`). */
typedef struct {
    double root[3], body[9], legs[4 * LEG_ROW], tt[4];
    char support[4];
} Sample;

/* Sampling._frames, for one character */
INLINE void frames_at(const Bank *B, int64_t motion, double phase, Frames *out)
{
    const double *mo = B->motions + np_clip_index(motion, B->n_motions) * M_ROW;
    double n = mo[M_LENGTH];
    double ph = np_maximum(phase, 0.0);
    double cycles = floor(ph / n);
    double f = ph - cycles * n;
    double i0 = floor(f);
    double w = f - i0;
    /* between a cycle's last frame and the next's first the root has moved on by one
     * displacement: the cycle's fraction is counted */
    double next = i0 + 1.0;
    int seam = next >= n;
    cycles += seam ? w : 0.0;
    next = np_remainder(next, n);
    int64_t start = (int64_t)mo[M_START];
    /* unsigned: numpy's int64 addition wraps */
    int64_t g0 = (int64_t)((uint64_t)np_to_int64(i0) + (uint64_t)start);
    int64_t g1 = (int64_t)((uint64_t)np_to_int64(next) + (uint64_t)start);
    out->a = B->frames + np_clip_index(g0, B->n_frames) * F_ROW;
    out->b = B->frames + np_clip_index(g1, B->n_frames) * F_ROW;
    out->w = w;
    out->one_minus_w = 1.0 - w;
    out->cycles = cycles;
    out->motion = mo;
}

/* Sampling._lerp of the row entries [from, from + n) */
INLINE void lerp(const Frames *F, int from, int n, double *out)
{
    for (int i = 0; i < n; i++) {
        double x = F->a[from + i] * F->one_minus_w;
        x += F->b[from + i] * F->w;
        out[i] = x;
    }
}

/* Sampling._root_and_frames: the root with its cycles' displacement */
INLINE void root_at(const Bank *B, int64_t motion, double phase, Frames *F, double root[3])
{
    frames_at(B, motion, phase, F);
    lerp(F, F_ROOT, 3, root);
    for (int i = 0; i < 3; i++)
        root[i] += F->cycles * F->motion[M_DISP + i];
}

/* One leg's frames to touchdown and support at F (the nearest frame's) */
INLINE void leg_support(const Frames *F, int leg, Sample *s)
{
    const double *near = (F->w >= 0.5 ? F->b : F->a) + F_LEGS + leg * LEG_ROW;
    s->tt[leg] = near[L_TT];
    s->support[leg] = near[L_SUPPORT] != 0.0;
}

/* Sampling._sample; with lead (4 frames, or NULL), each leg's channels, frames to touchdown
 * and support at phase + lead[leg] of its own (Sampling._leg_frames) */
INLINE void sample_at(const Bank *B, int64_t motion, double phase, const double *lead,
                      Sample *s)
{
    Frames F;
    root_at(B, motion, phase, &F, s->root);
    lerp(&F, F_BODY, 9, s->body);
    if (lead == NULL) { /* every leg at the trunk's frame: one run of the rows */
        lerp(&F, F_LEGS, 4 * LEG_ROW, s->legs);
        for (int leg = 0; leg < 4; leg++)
            leg_support(&F, leg, s);
        return;
    }
    for (int leg = 0; leg < 4; leg++) {
        Frames L;
        frames_at(B, motion, phase + lead[leg], &L);
        lerp(&L, F_LEGS + leg * LEG_ROW, LEG_ROW, s->legs + leg * LEG_ROW);
        leg_support(&L, leg, s);
    }
}

/* Sampling._advance: phase + fps[motion]·dt·rate */
INLINE double advanced(const Bank *B, int64_t motion, double phase, double dt, double rate)
{
    double step = B->motions[np_clip_index(motion, B->n_motions) * M_ROW + M_FPS];
    step *= dt;
    step *= rate;
    return phase + step;
}

/* The ground height of a motion (bank.ground, clipped index) */
INLINE double ground_of(const Bank *B, int64_t motion)
{
    return B->motions[np_clip_index(motion, B->n_motions) * M_ROW + M_GROUND];
}

/* One motion's step for one character: its phase advanced by dt, its sample there, and the
 * root's move over the step (root - the root before) */
INLINE void step_motion(const Bank *B, int64_t motion, double *phase, double dt, double rate,
                        const double *lead, Sample *s, double moved[3])
{
    Frames F;
    double before[3];
    root_at(B, motion, *phase, &F, before);
    *phase = advanced(B, motion, *phase, dt, rate);
    sample_at(B, motion, *phase, lead, s);
    for (int i = 0; i < 3; i++)
        moved[i] = s->root[i] - before[i];
}

/* One character's legs: its segment lengths l[segment][leg], upper and distal per leg. */
typedef struct {
    double l[4][4], upper[4], distal[4];
} Legs;

enum { LEG_SCALARS = 1 * 3 }; /* (the channel's first value) */

/* Blending._plane_heights: per plane channel and leg, the height of the joint the plane
 * places over its axis, from a sample's leg scalars */
INLINE void plane_heights(const Legs *L, const double *legs, double h[3][4])
{
    for (int leg = 0; leg < 4; leg++) {
        double s0 = np_minimum(LV(legs, LEG_SCALARS + 0, leg), 1.0);
        double s1 = np_minimum(LV(legs, LEG_SCALARS + 1, leg), 1.0);
        double s2 = np_minimum(LV(legs, LEG_SCALARS + 2, leg), 1.0);
        double base[3], r1[3], r2[3];
        base[0] = L->upper[leg] + L->distal[leg];
        base[0] *= s2;
        base[1] = L->upper[leg] * s0;
        base[2] = L->distal[leg] * s1;
        r1[0] = base[1], r1[1] = L->l[0][leg], r1[2] = L->l[2][leg];
        r2[0] = base[2], r2[1] = L->l[1][leg], r2[2] = L->l[3][leg];
        for (int i = 0; i < 3; i++) {
            /* z = (d² + r1² − r2²) / 2d, height = √max(r1² − z², 0) */
            double rr1 = r1[i] * r1[i];
            double z = base[i] * base[i];
            z += rr1;
            z -= r2[i] * r2[i];
            double d = np_maximum(base[i], 1e-12);
            d *= 2.0;
            z /= d;
            z = z * z;
            h[i][leg] = sqrt(np_maximum(rr1 - z, 0.0));
        }
    }
}

/* the plane channels of a sample's legs weighted by their joints' heights */
INLINE void weigh_planes(double *legs, double h[3][4])
{
    for (int i = 0; i < 3; i++)
        for (int comp = 0; comp < 3; comp++)
            for (int leg = 0; leg < 4; leg++)
                LV(legs, (PLANE0 + i) * 3 + comp, leg) *= h[i][leg];
}

/* |plane_leg| of a sample's leg (blending._length) */
static inline double plane_length(const double *legs, int leg)
{
    double p[3];
    for (int comp = 0; comp < 3; comp++)
        p[comp] = LV(legs, PLANE0 * 3 + comp, leg);
    return sqrt(inner3(p, p));
}

/* blending._coherence: the blended wrist planes divided by the blend of their lengths */
static void coherence(double *legs, const double whole[4])
{
    for (int comp = 0; comp < 3; comp++)
        for (int leg = 0; leg < 4; leg++)
            LV(legs, PLANE0 * 3 + comp, leg) /= np_maximum(whole[leg], 1e-300);
}

/* The crowd's state and outputs (the tuple's arrays, see k_posture). */
typedef struct {
    Py_ssize_t C, K;
    int64_t *motion, *next_motion;
    const int64_t *extra_motion;
    double *phase, *next_phase, *blend_from, *blend_to, *extra_phase;
    double *rate, *next_rate, *lead, *next_lead;
    const double *lengths, *upper, *distal, *weights;
    const double *levels; /* (M, LEVELS, C): Crowd.stance_table */
    Py_ssize_t M;
    double *out;
    char *stance;
} Crowd;

/* character c's leads (4, C) into l, or NULL where no leg leads (Crowd._leads: numpy then
 * samples the legs with the trunk, the same values) */
INLINE const double *leads_of(const double *lead, Py_ssize_t c, Py_ssize_t C, double l[4])
{
    int any = 0;
    for (int leg = 0; leg < 4; leg++) {
        l[leg] = lead[leg * C + c];
        any |= l[leg] != 0.0;
    }
    return any ? l : NULL;
}

/* character c's legs */
INLINE void legs_of(const Crowd *S, Py_ssize_t c, Legs *L)
{
    Py_ssize_t C = S->C;
    for (int seg = 0; seg < 4; seg++)
        for (int leg = 0; leg < 4; leg++)
            L->l[seg][leg] = AT3(S->lengths, seg, leg, 4, c, C);
    for (int leg = 0; leg < 4; leg++) {
        L->upper[leg] = AT2(S->upper, leg, c, C);
        L->distal[leg] = AT2(S->distal, leg, c, C);
    }
}

/* Sampling._stance_level: character c's stance levels on `motion` into l, or l += their
 * product by w (add) */
INLINE void stance_level(const Crowd *S, int64_t motion, Py_ssize_t c, double w, int add,
                         double l[LEVELS])
{
    Py_ssize_t m = np_clip_index(motion, S->M), C = S->C;
    for (int i = 0; i < LEVELS; i++) {
        double x = S->levels[(m * LEVELS + i) * C + c];
        if (add)
            l[i] += x * w;
        else
            l[i] = x;
    }
}

/* Blending._blend_gait_change for a character that is blending (a is its posture, in place;
 * velocity and height in v[0..3]) */
INLINE void blend_gait_change(const Bank *B, const Crowd *S, const Legs *L, Py_ssize_t c,
                              double t, double dt, Sample *a, double v[4], double level[LEVELS])
{
    int64_t incoming = S->next_motion[c];
    Sample b;
    double moved[3], l[4];
    step_motion(B, incoming, &S->next_phase[c], dt, S->next_rate[c],
                leads_of(S->next_lead, c, S->C, l), &b, moved);
    double span = S->blend_to[c] - S->blend_from[c];
    double w = t - S->blend_from[c];
    w /= span;
    w = clip(w, 0.0, 1.0);
    double rise = 3.0 - w * 2.0; /* smoothstep */
    double smooth = w * w;
    smooth *= rise;
    w = smooth;
    double keep = 1.0 - w;
    for (int i = 0; i < 3; i++) { /* velocity (1 - w) + (root_b - before_b) w */
        v[i] *= keep;
        v[i] += moved[i] * w;
    }
    v[3] *= keep;
    v[3] += (b.root[1] - ground_of(B, incoming)) * w;
    for (int i = 0; i < LEVELS; i++) /* the body's stance on each motion, mixed as they are */
        level[i] *= keep;
    stance_level(S, incoming, c, w, 1, level);
    for (int i = 0; i < 9; i++) {
        a->body[i] *= keep;
        a->body[i] += b.body[i] * w;
    }
    double ha[3][4], hb[3][4];
    plane_heights(L, a->legs, ha);
    plane_heights(L, b.legs, hb);
    weigh_planes(a->legs, ha);
    weigh_planes(b.legs, hb);
    double whole[4]; /* keep·|h_a p_a| + w·|h_b p_b| of the wrists' planes */
    for (int leg = 0; leg < 4; leg++) {
        double x = plane_length(a->legs, leg) * keep;
        whole[leg] = x + plane_length(b.legs, leg) * w;
    }
    for (int i = 0; i < 4 * LEG_ROW; i++) { /* (with the two unused of each leg) */
        a->legs[i] *= keep;
        a->legs[i] += b.legs[i] * w;
    }
    coherence(a->legs, whole);
    for (int leg = 0; leg < 4; leg++) {
        a->support[leg] = b.support[leg];
        a->tt[leg] = b.tt[leg];
    }
    if (t >= S->blend_to[c]) { /* the new motion is now the only one */
        S->motion[c] = S->next_motion[c];
        S->phase[c] = S->next_phase[c];
        S->rate[c] = S->next_rate[c];
        for (int leg = 0; leg < 4; leg++)
            S->lead[leg * S->C + c] = S->next_lead[leg * S->C + c];
        S->next_motion[c] = -1;
        S->blend_from[c] = INFINITY;
        S->blend_to[c] = INFINITY;
    }
}

/* Blending._blend_actions for a character with an action on (a, v in place) */
INLINE void blend_actions(const Bank *B, const Crowd *S, const Legs *L, Py_ssize_t c,
                          double dt, Sample *a, double v[4], double level[LEVELS])
{
    Py_ssize_t C = S->C;
#define W(k, part) S->weights[((Py_ssize_t)(k) * PARTS + (part)) * C + c]
    double wr = W(0, 0);
    for (int i = 0; i < 4; i++)
        v[i] *= wr;
    for (int i = 0; i < LEVELS; i++)
        level[i] *= wr;
    for (int i = 0; i < 9; i++)
        a->body[i] *= wr;
    double h[3][4];
    plane_heights(L, a->legs, h);
    weigh_planes(a->legs, h);
    double best[4];
    for (int leg = 0; leg < 4; leg++)
        best[leg] = W(0, 1 + leg);
    for (int leg = 0; leg < 4; leg++)
        for (int k = 0; k < LEG_ROW; k++)
            LV(a->legs, k, leg) *= best[leg];
    double whole[4]; /* Σ w·|h p| of the wrists' planes */
    for (int leg = 0; leg < 4; leg++)
        whole[leg] = plane_length(a->legs, leg);
    for (Py_ssize_t k = 0; k < S->K; k++) {
        int64_t m = S->extra_motion[k * C + c];
        if (m < 0)
            continue;
        Sample s;
        double moved[3];
        step_motion(B, m, &S->extra_phase[k * C + c], dt, S->rate[c], NULL, &s, moved);
        plane_heights(L, s.legs, h);
        weigh_planes(s.legs, h);
        double wk = W(k + 1, 0);
        for (int i = 0; i < 3; i++)
            v[i] += moved[i] * wk;
        v[3] += (s.root[1] - ground_of(B, m)) * wk;
        stance_level(S, m, c, wk, 1, level);
        for (int i = 0; i < 9; i++)
            a->body[i] += s.body[i] * wk;
        for (int leg = 0; leg < 4; leg++)
            for (int i = 0; i < LEG_ROW; i++) {
                LV(s.legs, i, leg) *= W(k + 1, 1 + leg);
                LV(a->legs, i, leg) += LV(s.legs, i, leg);
            }
        for (int leg = 0; leg < 4; leg++)
            whole[leg] += plane_length(s.legs, leg);
        /* a leg's support from the action that weighs most on it */
        for (int leg = 0; leg < 4; leg++) {
            double wl = W(k + 1, 1 + leg);
            if (wl > best[leg]) {
                a->support[leg] = s.support[leg];
                a->tt[leg] = s.tt[leg];
            }
            best[leg] = np_maximum(best[leg], wl);
        }
    }
    coherence(a->legs, whole);
#undef W
}

/* Outputs of TILE characters, written to the crowd's arrays together: a character's 81
 * values go to 81 rows, and written one by one each row's cache line is evicted (by the bank's
 * reads) before the next characters fill it. */
enum { TILE = 16 };
typedef struct {
    double out[O_ROWS][TILE];
    char stance[4][TILE];
} Tile;

/* Where a character's outputs go: row i at out[i * stride] (the crowd's arrays, or a tile). */
typedef struct {
    double *out;
    char *stance;
    Py_ssize_t stride;
} Column;

/* Crowd._posture for character c */
INLINE void posture_of(const Bank *B, const Crowd *S, Py_ssize_t c, double t, double dt,
                       Column o)
{
    Py_ssize_t C = S->C;
    int64_t motion = S->motion[c];
    Sample a;
    double v[4]; /* this step's move of the root, and the height over the motion's ground */
    double l[4];
    step_motion(B, motion, &S->phase[c], dt, S->rate[c], leads_of(S->lead, c, C, l), &a, v);
    v[3] = a.root[1] - ground_of(B, motion);
    double level[LEVELS];
    stance_level(S, motion, c, 0.0, 0, level);
    int blending = isfinite(S->blend_from[c]) && t >= S->blend_from[c];
    int acting = 0;
    for (Py_ssize_t k = 0; k < S->K; k++)
        acting |= S->extra_motion[k * C + c] >= 0;
    Legs L; /* read only by the blends (24 arrays: most characters skip them) */
    if (blending || acting)
        legs_of(S, c, &L);
    if (blending)
        blend_gait_change(B, S, &L, c, t, dt, &a, v, level);
    if (S->next_motion[c] >= 0 && !blending) { /* a pending change's motion runs on */
        int64_t incoming = S->next_motion[c];
        S->next_phase[c] = advanced(B, incoming, S->next_phase[c], dt, S->next_rate[c]);
    }
    if (acting)
        blend_actions(B, S, &L, c, dt, &a, v, level);
    for (int i = 0; i < 4; i++)
        o.out[(O_VELOCITY + i) * o.stride] = v[i]; /* velocity, then height */
    for (int i = 0; i < 9; i++)
        o.out[(O_BODY + i) * o.stride] = a.body[i];
    for (int leg = 0; leg < 4; leg++) /* (channel, component, leg) */
        for (int k = 0; k < LEG_VALUES / 4; k++)
            o.out[(O_LEGS + 4 * k + leg) * o.stride] = LV(a.legs, k, leg);
    for (int leg = 0; leg < 4; leg++) {
        o.out[(O_TT + leg) * o.stride] = a.tt[leg];
        o.stance[leg * o.stride] = a.support[leg];
    }
    for (int i = 0; i < LEVELS; i++)
        o.out[(O_LEVEL + i) * o.stride] = level[i];
}

/* a full tile's characters from c0 into the crowd's outputs, row by row */
INLINE void flush_tile(const Crowd *S, const Tile *T, Py_ssize_t c0)
{
    for (int i = 0; i < O_ROWS; i++)
        for (int j = 0; j < TILE; j++) /* a constant count: unrolled, vector stores */
            AT2(S->out, i, c0 + j, S->C) = T->out[i][j];
    for (int leg = 0; leg < 4; leg++)
        for (int j = 0; j < TILE; j++)
            AT2(S->stance, leg, c0 + j, S->C) = T->stance[leg][j];
}

/* the rows posture_of reads and writes, those every character touches first (Rows keeps
 * MAX_ROWS: a crowd with many actions or motions has its weights' and levels' last rows left
 * to the hardware) */
static void posture_rows(const Crowd *S, Rows *R)
{
    Py_ssize_t C = S->C;
    const void *one[] = {S->motion, S->phase, S->rate, S->next_motion, S->next_phase,
                         S->blend_from, S->blend_to, S->next_rate};
    for (int i = 0; i < 8; i++)
        rows_add(R, one[i], 1, C, 8);
    rows_add(R, S->lead, 4, C, 8);
    rows_add(R, S->out, O_ROWS, C, 8);
    rows_add(R, S->stance, 4, C, 1);
    rows_add(R, S->extra_motion, S->K, C, 8);
    rows_add(R, S->extra_phase, S->K, C, 8);
    rows_add(R, S->next_lead, 4, C, 8);
    rows_add(R, S->lengths, 16, C, 8); /* the blends' */
    rows_add(R, S->upper, 4, C, 8);
    rows_add(R, S->distal, 4, C, 8);
    rows_add(R, S->levels, S->M * LEVELS, C, 8);
    rows_add(R, S->weights, (S->K + 1) * PARTS, C, 8);
}

/* every character: TILE by TILE through a tile, the rest (and small crowds, whose output
 * rows are close) straight into the outputs; the rows of the characters AHEAD prefetched
 * (at 10,000 characters the ~180 rows stream from memory, too many streams for the hardware's
 * prefetchers) */
CLONES static void posture_all(const Bank *B, const Crowd *S, double t, double dt,
                               DriveAfter *D)
{
    Tile T;
    Rows R = {0};
    Py_ssize_t c = 0;
    if (S->C >= 8 * TILE)
        posture_rows(S, &R);
    for (; S->C >= 8 * TILE && c + TILE <= S->C; c += TILE) {
        for (int j = 0; j < TILE; j++) {
            rows_prefetch(&R, c + j, S->C);
            if (D != NULL)
                drive_after_prefetch(D, c + j);
            posture_of(B, S, c + j, t, dt, (Column){&T.out[0][j], &T.stance[0][j], TILE});
        }
        flush_tile(S, &T, c);
        if (D != NULL) /* (the tile's outputs still in the cache) */
            drive_after_run(D, c, TILE, t, dt);
    }
    Py_ssize_t rest = c;
    for (; c < S->C; c++)
        posture_of(B, S, c, t, dt, (Column){S->out + c, S->stance + c, S->C});
    if (D != NULL)
        drive_after_run(D, rest, S->C - rest, t, dt);
}

/* posture_all's arguments, and posture_all with the drive's after (or NULL) */
typedef struct {
    const Bank *B;
    const Crowd *S;
    double t, dt;
} Pass;

static void posture_pass(DriveAfter *D, void *context)
{
    const Pass *P = context;
    Py_BEGIN_ALLOW_THREADS
    posture_all(P->B, P->S, P->t, P->dt, D);
    Py_END_ALLOW_THREADS
}

/* posture(arrays, t, dt, C, K, N, M[, binding[, drive, drive_binding]]): arrays = (frames
 * (N, 92), motions (M, 7), motion, phase, rate, next_motion, next_phase, blend_from, blend_to
 * (C each), extra_motion, extra_phase (K, C), lengths (4, 4, C), upper, distal (4, C),
 * weights (K + 1, 5, C), out (95, C), stance (4, C) bool, next_rate (C), lead, next_lead
 * (4, C), stance levels (M, 6, C)); a binding from `binding()` keeps their buffers for the
 * next call. With `drive` (drive_after's arrays, on these outputs), drive_after runs in the
 * same pass (drive.c's DriveAfter). */
PyObject *k_posture(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *binding = NULL, *drive = NULL, *drive_binding = NULL;
    double t, dt;
    Py_ssize_t C, K, N, M;
    if (!PyArg_ParseTuple(args, "O!ddnnnn|OOO", &PyTuple_Type, &arrays, &t, &dt, &C, &K, &N,
                          &M, &binding, &drive, &drive_binding))
        return NULL;
    if (PyTuple_GET_SIZE(arrays) != 21 || C < 0 || K < 0 || N < 1 || M < 1) {
        PyErr_SetString(PyExc_ValueError, "engine kernel posture: 21 arrays, C, K >= 0 and "
                        "N, M >= 1 expected");
        return NULL;
    }
    if (!sizes_ok("posture", K, 1) || !sizes_ok("posture", K + 1, C)
        || !sizes_ok("posture", N, 1) || !sizes_ok("posture", M, 1))
        return NULL;
    Views V;
    views_init(&V, "posture");
    Bank B = {.n_frames = N, .n_motions = M};
    Crowd S = {.C = C, .K = K, .M = M};
    int ok = views_bind(&V, binding)
        && (B.frames = view(&V, arrays, 0, 'd', N * F_ROW, 0))
        && (B.motions = view(&V, arrays, 1, 'd', M * M_ROW, 0))
        && (S.motion = view(&V, arrays, 2, 'q', C, 1))
        && (S.phase = view(&V, arrays, 3, 'd', C, 1))
        && (S.rate = view(&V, arrays, 4, 'd', C, 1))
        && (S.next_motion = view(&V, arrays, 5, 'q', C, 1))
        && (S.next_phase = view(&V, arrays, 6, 'd', C, 1))
        && (S.blend_from = view(&V, arrays, 7, 'd', C, 1))
        && (S.blend_to = view(&V, arrays, 8, 'd', C, 1))
        && (S.extra_motion = view(&V, arrays, 9, 'q', K * C, 0))
        && (S.extra_phase = view(&V, arrays, 10, 'd', K * C, 1))
        && (S.lengths = view(&V, arrays, 11, 'd', 16 * C, 0))
        && (S.upper = view(&V, arrays, 12, 'd', 4 * C, 0))
        && (S.distal = view(&V, arrays, 13, 'd', 4 * C, 0))
        && (S.weights = view(&V, arrays, 14, 'd', (K + 1) * PARTS * C, 0))
        && (S.out = view(&V, arrays, 15, 'd', O_ROWS * C, 1))
        && (S.stance = view(&V, arrays, 16, '?', 4 * C, 1))
        && (S.next_rate = view(&V, arrays, 17, 'd', C, 0))
        && (S.lead = view(&V, arrays, 18, 'd', 4 * C, 1))
        && (S.next_lead = view(&V, arrays, 19, 'd', 4 * C, 0))
        && (S.levels = view(&V, arrays, 20, 'd', M * LEVELS * C, 0));
    Pass P = {&B, &S, t, dt};
    if (ok && drive != NULL && drive != Py_None)
        ok = drive_after_with(drive, drive_binding, C, posture_pass, &P);
    else if (ok)
        posture_pass(NULL, &P);
    views_release(&V);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}
