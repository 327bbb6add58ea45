/* Stage: the feet's contacts, the C twin of engine/contacts.py's FootContacts.update (with
 * _swing, _land, _stretch, _begin_landing and _min_jerk): for each character and each of its
 * four feet, the same decisions and the same arithmetic as the numpy masks, in their order
 * (kernel.h). The numpy code's `count()` and `warm` gates only skip work or allocate its
 * workspace: here they are the per-foot conditions themselves.
 *
 * Called as contacts(fields, dt, started, terrain_spec, constants[, binding]) by
 * engine/contacts.py's ContactsJob.run: fields a dict of the job's arrays by name (the
 * FootContacts state, then ext (3, 4, C: the motion's tips, moved in place to the contacts'),
 * stance, swing_s, base (4, C: the ground each foot's motion stands on), changing (C,),
 * tip_ground (4, C, out: the terrain under every tip) and shoulder (3, 4, C, or None: no
 * stretched-leg rule)), constants a dict of contacts.py's constants by name (FIELDS and
 * CONSTANTS below list them), binding one from `binding()` (kernel.h) that keeps the buffers
 * for the next call. Returns None; the caller returns FootContacts.planted. */
#include <stddef.h>

#include "kernel.h"

/* FootContacts' arrays (the order of FootContacts._STATE) and the call's inputs. */
typedef struct {
    char *planted;
    double *footprint, *progress, *rate;
    const double *clear, *contact, *clear_planned, *leave2, *stretch2, *full2;
    char *landing;
    double *land_from, *land_v, *land_u, *land_rate;
    char *prev_stance;
    double *down_s, *prev_tip, *prev_speed;
    const double *accel;
    char *planned;
    double *offset, *prev, *prev_h;
    char *stepped;
    double *reach2;
    /* inputs and outputs of the call */
    double *ext, *tip_ground;
    const char *stance, *changing;
    const double *swing_s, *base, *shoulder;
    Py_ssize_t C, N; /* characters, and N = 4 C (the stride of a (3, 4, C) component) */
    double dt, dt_v; /* the step, and max(dt, 1e-9) (the velocities' divisor) */
    int started;
    /* per foot: the contacts' times, the body's own (FootContacts.set_leg_metres) */
    const double *min_stance, *min_swing, *land_min, *land_max, *step_ahead;
    double rise, land_at, ask_after, step2, lift, skim_speed, skim_height, glide_speed;
    double stretch_ahead, landed2, still_speed; /* STRETCH_AHEAD_S, LANDED_BEYOND², STILL_LEGLEN_S / CONTACT_LEGLEN */
    Terrain T;
} Feet;

/* _min_jerk: m(s) = s³ (10 − 15 s + 6 s²) in numpy's order */
INLINE double min_jerk(double s)
{
    double out = s * 6.0;
    out -= 15.0;
    out *= s;
    out += 10.0;
    out *= s;
    out *= s;
    out *= s;
    return out;
}

/* Whether the planted foot k lifts this frame (the motion's tip ext, its height clear_m over
 * ground its stance stands on): its support ended after MIN_STANCE_S or its tip left the ground,
 * or its leg is stretched and stretching further or beyond its length (1; its reach² kept in reach2); or, still supported, the motion has left it STEP_LEGLEN behind or will
 * within STEP_AHEAD_S at the tip's velocity tip_v (× dt), or its leg is stretched (2: a planned
 * step); or, its flag still on, the motion's tip rises above LIFT_CONTACTS contact heights (3: the
 * motion's own lift, flagged late). */
INLINE int lifts(Feet *f, Py_ssize_t k, double clear_m, const double tip_v[3])
{
    const Py_ssize_t N = f->N;
    const double *ext = f->ext, *fp = f->footprint;
    int stretched = 0;
    double gap = ext[k] - fp[k];
    gap *= gap;
    double gap_z = ext[2 * N + k] - fp[2 * N + k];
    gap += gap_z * gap_z;
    if (f->shoulder != NULL) {
        const double *sh = f->shoulder;
        double r[3];
        for (int i = 0; i < 3; i++) {
            r[i] = fp[i * N + k] - sh[i * N + k];
            r[i] *= r[i];
        }
        double d2 = r[0] + r[1];
        d2 += r[2];
        /* foreseen STRETCH_AHEAD_S ahead at the rate it grows (reach2 is +inf the first frame
         * down), and stretching further, or beyond the leg's whole length */
        double ahead2 = np_maximum(d2 - f->reach2[k], 0.0);
        ahead2 *= f->stretch_ahead / f->dt_v;
        ahead2 += d2;
        /* (LANDED_BEYOND² of it the frame it is put down, its motion's tip within STEP_LEGLEN) */
        double full2 = f->full2[k];
        if (!isfinite(f->reach2[k]) && !(gap > f->leave2[k] * f->step2))
            full2 *= f->landed2;
        stretched = ahead2 > f->stretch2[k] && (d2 > f->reach2[k] || d2 > full2);
        f->reach2[k] = d2;
    }
    if (f->stance[k] && f->down_s[k] >= f->min_stance[k]) {
        const double frames = f->step_ahead[k] / f->dt_v;
        double ahead[3];
        for (int i = 0; i < 3; i += 2) {
            ahead[i] = tip_v[i] * frames;
            ahead[i] += ext[i * N + k];
            ahead[i] -= fp[i * N + k];
            ahead[i] *= ahead[i];
        }
        double a2 = ahead[0] + ahead[2];
        if (np_maximum(a2, gap) > f->leave2[k] * f->step2)
            return 2;
    }
    if (stretched) /* (still supported, a step) */
        return f->stance[k] ? 2 : 1;
    if (f->stance[k]) /* its flag on: lifts if the motion's tip has risen and goes on rising (3) */
        return (clear_m > f->contact[k] * f->lift && tip_v[1] > 0.0
                && f->down_s[k] >= f->min_stance[k]) ? 3 : 0;
    int lifting = clear_m > f->contact[k];
    lifting |= gap > f->leave2[k];
    lifting |= f->down_s[k] >= f->min_stance[k] && f->prev_stance[k];
    return lifting;
}

/* _stretch: a planned swing lasts long enough for its travel (its duration returned). */
INLINE double stretch(const Feet *f, Py_ssize_t k, const double tip_v[3], double duration)
{
    const Py_ssize_t N = f->N;
    const double *ext = f->ext, *fp = f->footprint;
    double dx = ext[k] - fp[k], dz = ext[2 * N + k] - fp[2 * N + k];
    double d = sqrt(dx * dx + dz * dz); /* _ground_length: not hypot (numpy's is SIMD code) */
    double v = sqrt(tip_v[0] * tip_v[0] + tip_v[2] * tip_v[2]);
    v *= duration;
    v /= f->dt_v;
    d += v;
    d *= 5.77;
    d /= f->accel[k];
    d = sqrt(d);
    return np_maximum(duration, d);
}

/* The lift-off of foot k (of character c; `lifting` as lifts() says): its swing's progress,
 * rate, kind (planned during a change or for a step) and start gap. */
INLINE void begin_swing(Feet *f, Py_ssize_t k, Py_ssize_t c, const double tip_v[3],
                        double clear_m, int lifting)
{
    const Py_ssize_t N = f->N;
    const int step = lifting == 2;
    f->progress[k] = 0.0;
    double r = np_maximum(f->swing_s[k], f->min_swing[k]);
    /* (the motion's own lift flagged late (3) follows the motion) */
    f->planned[k] = (f->changing[c] && lifting != 3) || step;
    f->stepped[k] = (char)step;
    if (f->planned[k])
        r = stretch(f, k, tip_v, r);
    f->rate[k] = 1.0 / r;
    f->planted[k] = 0;
    /* the gap from the motion's tip of the last frame; its height over the terrain from 0 */
    for (int i = 0; i < 3; i += 2) {
        double gap = f->footprint[i * N + k] - f->ext[i * N + k];
        gap += tip_v[i];
        f->offset[i * N + k] = gap;
    }
    f->offset[N + k] = tip_v[1] - clear_m;
}

/* _resume: foot k (landing) follows the motion's swing again from where it is */
INLINE void resume(Feet *f, Py_ssize_t k, const double tip_v[3], double clear_m)
{
    const Py_ssize_t N = f->N;
    f->landing[k] = 0;
    f->planned[k] = 0;
    f->stepped[k] = 0;
    f->progress[k] = 0.0;
    f->rate[k] = 1.0 / np_maximum(f->swing_s[k], f->min_swing[k]);
    for (int i = 0; i < 3; i += 2) {
        double gap = f->prev[i * N + k] - f->ext[i * N + k];
        gap += tip_v[i];
        f->offset[i * N + k] = gap;
    }
    double h = f->prev_h[k] - clear_m;
    f->offset[N + k] = h + tip_v[1];
    for (int i = 0; i < 3; i += 2) /* where this swing starts */
        f->footprint[i * N + k] = f->prev[i * N + k];
}

/* _swing: the swing tip of foot k at progress s into out, its height over the terrain and
 * the terrain under it. */
INLINE void swing_tip(const Feet *f, Py_ssize_t k, Py_ssize_t c, double s, double out[3],
                      double *height, double *ground)
{
    const Py_ssize_t N = f->N;
    const double *ext = f->ext;
    double h;
    if (f->planned[k]) { /* planned: (1 − m') · footprint + m' · ext */
        double u = s - f->rise;
        u /= f->land_at - f->rise;
        u = clip(u, 0.0, 1.0);
        double mp = min_jerk(u);
        double kp = 1.0 - mp;
        for (int i = 0; i < 3; i += 2) {
            double plan = f->footprint[i * N + k] * kp;
            plan += ext[i * N + k] * mp;
            out[i] = plan;
        }
        h = ext[N + k] - f->base[k];
        h *= mp;
    } else { /* following: ext + (1 − m) · offset */
        double m = min_jerk(s);
        double keep = 1.0 - m;
        for (int i = 0; i < 3; i += 2) {
            out[i] = f->offset[i * N + k] * keep;
            out[i] += ext[i * N + k];
        }
        h = ext[N + k] - f->base[k];
        h += f->offset[N + k] * keep;
    }
    double arc = s * M_PI;
    arc = sin(arc);
    arc *= arc;
    arc *= f->planned[k] ? f->clear_planned[k] : f->clear[k];
    h = np_maximum(h, arc);
    if (s < 0.5 && !f->planned[k]) { /* a following swing leaves the ground before it moves */
        double up = min_jerk(np_minimum(s / f->rise, 1.0));
        up *= f->contact[k];
        up *= f->lift;
        h = np_maximum(h, up);
        double rise = h - f->contact[k];
        rise /= f->contact[k];
        rise /= f->lift - 1.0;
        rise = clip(rise, 0.0, 1.0);
        double g = rise * -2.0; /* 3u² − 2u³ */
        g += 3.0;
        g *= rise;
        g *= rise;
        for (int i = 0; i < 3; i += 2) {
            double d = out[i] - f->footprint[i * N + k];
            d *= g;
            out[i] = d + f->footprint[i * N + k];
        }
    }
    *ground = terrain_at(&f->T, out[0], out[2]);
    out[1] = *ground + h;
    *height = h;
}

/* _skim: in the second half of a swing (it ends on the motion's tip, or lands by land_tip after),
 * foot k's tip (out, at progress s, its height and the ground under it) keeps SKIM_CONTACTS
 * contact heights × the smoothstep of its ground-plane speed over SKIM_LEGLEN_S */
INLINE void skim(const Feet *f, Py_ssize_t k, double s, double out[3], double *height,
                 double ground)
{
    if (!(s >= 0.5))
        return;
    const Py_ssize_t N = f->N;
    double dx = out[0] - f->prev[k], dz = out[2] - f->prev[2 * N + k];
    double u = sqrt(dx * dx + dz * dz);
    double ref = f->contact[k] * f->skim_speed;
    ref *= f->dt_v;
    u /= ref;
    u = clip(u, 0.0, 1.0);
    double sk = u * -2.0; /* 3u² − 2u³ */
    sk += 3.0;
    sk *= u;
    sk *= u;
    sk *= f->contact[k];
    sk *= f->skim_height;
    *height = np_maximum(*height, sk);
    out[1] = ground + *height;
}

/* _land: foot k's planned landing advanced by a frame; its tip into out, height and ground. */
INLINE void land_tip(Feet *f, Py_ssize_t k, double out[3], double *height, double *ground)
{
    const Py_ssize_t N = f->N;
    double u = f->land_u[k] + f->land_rate[k] * f->dt;
    u = np_minimum(u, 1.0);
    f->land_u[k] = u;
    double span = 1.0 / np_maximum(f->land_rate[k], 1e-9);
    double u2 = u * u;
    double glide = 1.0 - u;
    glide *= glide; /* (1 − u)⁴ as two squarings, as numpy's side */
    glide *= glide;
    glide = 1.0 - glide;
    glide *= span;
    glide /= 4.0; /* T (1 − (1 − u)⁴) / 4 */
    double x[3];
    for (int i = 0; i < 3; i += 2) {
        x[i] = f->land_v[i * N + k] * glide;
        x[i] += f->land_from[i * N + k];
    }
    double u3 = u2 * u;
    double h00 = u3 * 2.0;
    h00 -= u2 * 3.0;
    h00 += 1.0;
    double h10 = u3 - u2 * 2.0;
    h10 += u;
    h10 *= span;
    double h = f->land_from[N + k] * h00;
    h += f->land_v[N + k] * h10;
    /* kept above the contact height until its last quarter */
    double late = u - 0.75;
    late /= 0.25;
    late = clip(late, 0.0, 1.0);
    double floor_h = min_jerk(late);
    floor_h = 1.0 - floor_h;
    floor_h *= f->contact[k];
    floor_h *= 1.2;
    double vx = f->land_v[k], vz = f->land_v[2 * N + k]; /* a foot arriving still: no floor */
    double g = sqrt(vx * vx + vz * vz);
    g /= f->contact[k] * f->glide_speed;
    g = clip(g, 0.0, 1.0);
    double m = g * -2.0;
    m += 3.0;
    m *= g;
    m *= g;
    floor_h *= m;
    h = np_maximum(h, floor_h);
    *ground = terrain_at(&f->T, x[0], x[2]);
    out[0] = x[0];
    out[1] = *ground + h;
    out[2] = x[2];
    *height = h;
}

/* _begin_landing for foot k: from its tip now (ext, height) and its velocity since the last
 * frame, over the swing's remaining time. */
INLINE void begin_landing(Feet *f, Py_ssize_t k, double height)
{
    const Py_ssize_t N = f->N;
    const double *ext = f->ext;
    f->land_from[k] = ext[k];
    f->land_from[N + k] = height;
    f->land_from[2 * N + k] = ext[2 * N + k];
    for (int i = 0; i < 3; i += 2)
        f->land_v[i * N + k] = (ext[i * N + k] - f->prev[i * N + k]) / f->dt_v;
    f->land_v[N + k] = (height - f->prev_h[k]) / f->dt_v;
    double rest = 1.0 - f->progress[k];
    rest /= np_maximum(f->rate[k], 1e-9);
    rest = clip(rest, f->land_min[k], f->land_max[k]);
    f->land_rate[k] = 1.0 / rest;
    f->land_u[k] = 0.0;
    f->landing[k] = 1;
}

/* A planted foot k that stays (the end of update for it): on its footprint. */
INLINE void stay(Feet *f, Py_ssize_t k, int stance)
{
    const Py_ssize_t N = f->N;
    f->prev_stance[k] = (char)stance;
    f->down_s[k] += f->dt;
    for (int i = 0; i < 3; i++) {
        double at = f->footprint[i * N + k];
        f->ext[i * N + k] = at;
        f->prev[i * N + k] = at;
    }
    f->tip_ground[k] = f->footprint[N + k];
    f->prev_h[k] = 0.0;
}

/* FootContacts.update for foot `leg` of character c. */
INLINE void foot_step(Feet *f, Py_ssize_t leg, Py_ssize_t c)
{
    const Py_ssize_t N = f->N, k = leg * f->C + c;
    double *ext = f->ext;
    const int stance = f->stance[k] != 0;
    double clear_m = ext[N + k] - f->base[k];
    double tip_v[3]; /* × dt */
    for (int i = 0; i < 3; i++) {
        tip_v[i] = ext[i * N + k] - f->prev_tip[i * N + k];
        f->prev_tip[i * N + k] = ext[i * N + k];
    }
    /* the motion's tip still (under STILL_LEGLEN_S over the ground), and touching: low and
     * still or stopping within the frame at its present deceleration (_tips) */
    const double contact = f->contact[k];
    const double speed = sqrt(tip_v[0] * tip_v[0] + tip_v[2] * tip_v[2]);
    double lim = contact * f->still_speed;
    lim *= f->dt;
    const int is_still = speed <= lim;
    double ahead = speed * 2.0;
    ahead -= f->prev_speed[k];
    f->prev_speed[k] = speed;
    const int touching = (ahead <= lim || is_still) && clear_m <= contact;
    if (!f->planted[k]) /* (in the air: no reach to compare with the first frame down) */
        f->reach2[k] = INFINITY;
    if (f->planted[k]) {
        const int lifting = lifts(f, k, clear_m, tip_v);
        if (!lifting) { /* (a planted foot neither touches nor lands) */
            stay(f, k, stance);
            return;
        }
        begin_swing(f, k, c, tip_v, clear_m, lifting);
    }
    /* a landing the motion asked for, given up when the motion lifts the foot again (a
     * planned landing too, while the motion's tip rises: its foot is in the air) */
    if (f->landing[k] && !stance && (!f->planned[k] || f->stepped[k] || tip_v[1] > 0.0))
        resume(f, k, tip_v, clear_m);
    /* swinging */
    const int free = !f->landing[k]; /* swinging on the plan, not landing */
    double s = f->progress[k];
    if (free) { /* (the others' s += 0: unchanged) */
        s += f->rate[k] * f->dt;
        s = np_minimum(s, 1.0);
        f->progress[k] = s;
    }
    double height, ground, out[3];
    swing_tip(f, k, c, s, out, &height, &ground);
    const double touch_h = height; /* the height a touchdown is judged on */
    skim(f, k, s, out, &height, ground);
    if (!free)
        land_tip(f, k, out, &height, &ground);
    for (int i = 0; i < 3; i++)
        ext[i * N + k] = out[i];
    /* touchdown on the plan: the swing done, the tip low, the motion down or touching */
    int touch = (touching || stance) && s >= 1.0 - 1e-9;
    /* ... or, in the second half of a following swing, the motion's tip touches */
    touch |= touching && s >= f->ask_after && !f->planned[k];
    touch = touch && touch_h <= contact && free;
    /* the motion puts down a foot its plan cannot land now, or a planned swing is late */
    int ask = free && stance && !f->planned[k] && s >= f->ask_after && tip_v[1] <= 0.0;
    /* (a planned swing lands by plan only where its motion's foot is down or comes down more
     * than land_max after the plan's end; a step lands on the plan) */
    const double after = (1.0 - s) / np_maximum(f->rate[k], 1e-9) + f->land_max[k];
    const int down = stance && is_still; /* supported, its tip still */
    ask |= s >= f->land_at && (f->swing_s[k] > after || down) && f->planned[k] && free
           && !f->stepped[k];
    /* a step over, its tip high, unless its motion's tip will touch within the landing's
     * least time at its present descent */
    double soon = clear_m - contact;
    soon += tip_v[1] * f->land_min[k] / np_maximum(f->dt, 1e-9);
    ask |= s >= 1.0 - 1e-9 && f->stepped[k] && free && stance && soon > 0.0 && is_still;
    if (ask && !touch && f->started) /* (the first frame lands nothing: its supports touch) */
        begin_landing(f, k, height);
    touch |= f->land_u[k] >= 1.0 - 1e-9 && f->landing[k]; /* landings that are over */
    if (!f->started) /* the first frame: the motion's supports are down */
        touch |= stance;
    if (touch) {
        f->footprint[k] = ext[k];
        f->footprint[N + k] = ground;
        f->footprint[2 * N + k] = ext[2 * N + k];
        f->planted[k] = 1;
        f->landing[k] = 0;
        f->progress[k] = 1.0;
    }
    f->prev_stance[k] = (char)stance;
    f->down_s[k] += f->dt;
    if (touch) { /* on its new footprint (the first frame's feet: mid-stance, settled) */
        f->down_s[k] = f->started ? 0.0 : f->min_stance[k];
        ext[N + k] = ground;
        height = 0.0;
    }
    f->tip_ground[k] = ground;
    for (int i = 0; i < 3; i++)
        f->prev[i * N + k] = ext[i * N + k];
    f->prev_h[k] = height;
}

/* The job's fields (engine/contacts.py's ContactsJob.fields(), a dict), by name: its kind,
 * its size (N: one per foot, '3': three per foot, C: one per character), whether the stage
 * writes it, and where it goes in Feet. The names are the interface; this order is the
 * binding's. */
typedef struct {
    const char *name;
    char kind, size, writable;
    size_t at;
} Field;
#define FIELD(name, kind, size, w) {#name, kind, size, w, offsetof(Feet, name)}
static const Field FIELDS[] = {
    FIELD(planted, '?', 'N', 1), FIELD(footprint, 'd', '3', 1), FIELD(progress, 'd', 'N', 1),
    FIELD(rate, 'd', 'N', 1), FIELD(clear, 'd', 'N', 0), FIELD(contact, 'd', 'N', 0),
    FIELD(clear_planned, 'd', 'N', 0), FIELD(leave2, 'd', 'N', 0), FIELD(stretch2, 'd', 'N', 0),
    FIELD(full2, 'd', 'N', 0), FIELD(landing, '?', 'N', 1), FIELD(land_from, 'd', '3', 1),
    FIELD(land_v, 'd', '3', 1), FIELD(land_u, 'd', 'N', 1), FIELD(land_rate, 'd', 'N', 1),
    FIELD(prev_stance, '?', 'N', 1),
    FIELD(down_s, 'd', 'N', 1), FIELD(prev_tip, 'd', '3', 1), FIELD(prev_speed, 'd', 'N', 1),
    FIELD(accel, 'd', 'N', 0),
    FIELD(planned, '?', 'N', 1), FIELD(offset, 'd', '3', 1), FIELD(prev, 'd', '3', 1),
    FIELD(prev_h, 'd', 'N', 1), FIELD(stepped, '?', 'N', 1), FIELD(reach2, 'd', 'N', 1),
    FIELD(min_stance, 'd', 'N', 0), FIELD(min_swing, 'd', 'N', 0), FIELD(land_min, 'd', 'N', 0),
    FIELD(land_max, 'd', 'N', 0), FIELD(step_ahead, 'd', 'N', 0),
    FIELD(ext, 'd', '3', 1), FIELD(stance, '?', 'N', 0), FIELD(swing_s, 'd', 'N', 0),
    FIELD(base, 'd', 'N', 0), FIELD(changing, '?', 'C', 0), FIELD(tip_ground, 'd', 'N', 1),
    FIELD(shoulder, 'd', '3', 0), /* (last: None allowed, no stretched-leg rule) */
};
#undef FIELD
#define N_FIELDS ((Py_ssize_t)(sizeof FIELDS / sizeof FIELDS[0]))

/* The rows of one leg's feet in every field (kernel.h's Rows: ~45 rows, more streams than
 * the hardware's prefetchers follow at 10,000 characters) */
static void foot_rows(const Feet *f, Py_ssize_t leg, Rows *R)
{
    for (Py_ssize_t i = 0; i < N_FIELDS; i++) {
        const Field *d = &FIELDS[i];
        const char *base = *(char *const *)((const char *)f + d->at);
        int item = d->kind == 'd' ? 8 : 1;
        if (base == NULL)
            continue;
        if (d->size == 'C')
            rows_add(R, base, 1, f->C, item);
        else
            for (int k = 0; k < (d->size == '3' ? 3 : 1); k++)
                rows_add(R, base + (k * f->N + leg * f->C) * item, 1, f->C, item);
    }
}

/* Every foot of the crowd (one function, everything inlined, built for AVX2 and for any x86-64,
 * picked at load time: the same operations either way, so the same bits), its rows prefetched
 * ahead. */
CLONES static void feet_all(Feet *f)
{
    for (Py_ssize_t leg = 0; leg < 4; leg++) { /* (an array row after another: fewer streams) */
        Rows R = {0};
        foot_rows(f, leg, &R);
        for (Py_ssize_t c = 0; c < f->C; c++) {
            rows_prefetch(&R, c, f->C);
            foot_step(f, leg, c);
        }
    }
}

/* The job's constants (contacts.py's CONSTANTS, a dict), by name. */
typedef struct {
    const char *name;
    size_t at;
} Constant;
#define CONSTANT(name, field) {name, offsetof(Feet, field)}
static const Constant CONSTANTS[] = {
    CONSTANT("RISE", rise), CONSTANT("LAND_AT", land_at), CONSTANT("ASK_AFTER", ask_after),
    CONSTANT("STEP2", step2),
    CONSTANT("LIFT_CONTACTS", lift), CONSTANT("SKIM_SPEED", skim_speed),
    CONSTANT("SKIM_CONTACTS", skim_height), CONSTANT("GLIDE_SPEED", glide_speed),
    CONSTANT("STRETCH_AHEAD", stretch_ahead), CONSTANT("LANDED2", landed2),
    CONSTANT("STILL_SPEED", still_speed),
};
#undef CONSTANT
#define N_CONSTANTS ((Py_ssize_t)(sizeof CONSTANTS / sizeof CONSTANTS[0]))

/* the names as interned Python strings (made at the first call) */
static PyObject *FIELD_KEYS[N_FIELDS];

static int keys_ready(void)
{
    if (FIELD_KEYS[0] != NULL)
        return 1;
    for (Py_ssize_t i = 0; i < N_FIELDS; i++)
        if ((FIELD_KEYS[i] = PyUnicode_InternFromString(FIELDS[i].name)) == NULL)
            return 0;
    return 1;
}

/* Every field of the job into f, checked by name; 0 with an error set (naming the field). */
static int fields_of(Views *v, PyObject *fields, Feet *f)
{
    PyObject *changing = PyDict_GetItemString(fields, "changing");
    if (changing == NULL) {
        PyErr_SetString(PyExc_ValueError, "engine kernel contacts: no field 'changing'");
        return 0;
    }
    f->C = PyObject_Length(changing); /* characters: the rest is checked against it */
    if (f->C < 0 || !sizes_ok("contacts", f->C, 1))
        return 0;
    f->N = 4 * f->C;
    for (Py_ssize_t i = 0; i < N_FIELDS; i++) {
        const Field *d = &FIELDS[i];
        const Py_ssize_t items = d->size == 'C' ? f->C : (d->size == '3' ? 3 * f->N : f->N);
        void **slot = (void **)((char *)f + d->at);
        if (i == N_FIELDS - 1) { /* shoulder: None for no stretched-leg rule */
            PyObject *o = PyDict_GetItemWithError(fields, FIELD_KEYS[i]);
            if (o == NULL && PyErr_Occurred())
                return 0;
            if (o == NULL || o == Py_None) {
                *slot = NULL;
                continue;
            }
        }
        *slot = view_named(v, fields, FIELD_KEYS[i], d->name, i, d->kind, items, d->writable);
        if (*slot == NULL)
            return 0;
    }
    return 1;
}

/* Every constant into f, by name; 0 with an error set. */
static int constants_of(PyObject *constants, Feet *f)
{
    if (!PyDict_Check(constants)) {
        PyErr_SetString(PyExc_TypeError, "engine kernel contacts: constants must be a dict");
        return 0;
    }
    for (Py_ssize_t i = 0; i < N_CONSTANTS; i++) {
        PyObject *o = PyDict_GetItemString(constants, CONSTANTS[i].name);
        double x = o != NULL ? PyFloat_AsDouble(o) : -1.0;
        if (o == NULL || (x == -1.0 && PyErr_Occurred())) {
            if (!PyErr_Occurred())
                PyErr_Format(PyExc_ValueError, "engine kernel contacts: no constant '%s'",
                             CONSTANTS[i].name);
            return 0;
        }
        *(double *)((char *)f + CONSTANTS[i].at) = x;
    }
    return 1;
}

/* contacts(fields, dt, started, terrain spec, constants[, binding]): one step of every foot
 * (ContactsJob.run); fields and constants are dicts, read by name. */
PyObject *k_contacts(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *fields, *spec, *constants, *binding = NULL;
    Feet f;
    memset(&f, 0, sizeof f);
    if (!PyArg_ParseTuple(args, "O!dpOO|O", &PyDict_Type, &fields, &f.dt, &f.started, &spec,
                          &constants, &binding))
        return NULL;
    if (!keys_ready() || !constants_of(constants, &f))
        return NULL;
    f.dt_v = f.dt < 1e-9 ? 1e-9 : f.dt; /* Python's max(dt, 1e-9) */
    Views v = {.n = 0, .stage = "contacts"};
    if (!views_bind(&v, binding) || !fields_of(&v, fields, &f) || !terrain_of(&v, spec, &f.T)) {
        views_release(&v);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    feet_all(&f);
    Py_END_ALLOW_THREADS
    views_release(&v);
    Py_RETURN_NONE;
}
