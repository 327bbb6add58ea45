/* The foot metrics of a recorded crowd (engine/quality.py, `crowd_figures`): the C twin of
 * numpy's `_pass`, a block of characters at a time, frame by frame, each character's
 * arithmetic numpy's in numpy's order (the same bits: a test compares the two). */
#include "kernel.h"

/* The figures of the rows of `whole` and `part` (quality.FIGURES' order). */
enum { SLIDE, SKATING, POP, PENETRATION, FIGURES };

/* numpy's last steps: the pop's root / dt, the penetration never below 0 nor -0.0 */
static inline void finish(double *out, Py_ssize_t i, Py_ssize_t n, double dt)
{
    AT2(out, POP, i, n) = sqrt(AT2(out, POP, i, n)) / dt;
    AT2(out, PENETRATION, i, n) = np_maximum(AT2(out, PENETRATION, i, n), 0.0) + 0.0;
}

/* quality.CONTACT_LEGLEN and SKATE_LEGLEN_PER_FRAME (from Python) */
typedef struct {
    double contact, skate;
} Limits;

/* Characters a pass takes, frame by frame: a frame's rows of the block's tips are read QB
 * consecutive values at a time (one character's frames lie 12 C values apart: frame after
 * frame, character after character, every load was another cache line and page), each
 * character's arithmetic the same operations in the same order as one at a time, in loops
 * over the block that the compiler turns into vector instructions. */
enum { QB = 256 };

typedef struct {
    double p[3][3][4][QB];   /* the tips in leg lengths at frames i, i - 1, i - 2, in turn */
    double anchor[2][4][QB]; /* x, z where the current down run began */
    double down[4][QB];      /* 1 where the foot was down at the frame before */
    double under[QB];        /* the terrain under one foot's tips (looked up) */
    /* frame i's worst foot: numpy's max(axis=1, initial=0.0) of the slides, the sum of the
     * skating feet, min(axis=1) of the heights, the pop's largest squared second difference */
    double slide[QB], skating[QB], lowest[QB], jump2[QB];
    double whole[FIGURES][QB]; /* the characters' figures over all frames, so far */
} Block;

/* Frame i of foot j for the block's n characters (from a): its tips in leg lengths, its
 * height over the terrain, the down run's anchor, its slide and whether it skates. */
INLINE void foot_frame(Block *B, const double *tips, const double *legs, const Terrain *ground,
                       const double *heights, const Limits *lim, Py_ssize_t i, int j,
                       Py_ssize_t a, Py_ssize_t n, Py_ssize_t C)
{
    /* (restrict: the block's rows are distinct, the recording only read) */
    const double *restrict x = &tips[(i * 12 + j) * C + a], *restrict y = x + 4 * C,
        *restrict z = x + 8 * C, *restrict leg = &legs[j * C + a];
    const double *restrict under = B->under; /* given (the run's own), or looked up */
    if (heights != NULL)
        under = &heights[(i * 4 + j) * C + a];
    else
        for (Py_ssize_t c = 0; c < n; c++)
            B->under[c] = terrain_at(ground, x[c], z[c]);
    double *restrict px = B->p[i % 3][0][j], *restrict py = B->p[i % 3][1][j],
        *restrict pz = B->p[i % 3][2][j];
    const double *restrict bx = B->p[(i + 2) % 3][0][j], *restrict bz = B->p[(i + 2) % 3][2][j];
    double *restrict ax = B->anchor[0][j], *restrict az = B->anchor[1][j];
    double *restrict down_before = B->down[j], *restrict lowest = B->lowest;
    double *restrict slides = B->slide, *restrict skating = B->skating;
    const double contact = lim->contact, skate = lim->skate;
#pragma GCC ivdep
    for (Py_ssize_t c = 0; c < n; c++) {
        double nx = x[c] / leg[c], nz = z[c] / leg[c];
        px[c] = nx;
        py[c] = y[c] / leg[c];
        pz[c] = nz;
        double h = y[c] - under[c];
        h /= leg[c];
        lowest[c] = np_minimum(lowest[c], h); /* (+inf at foot 0: h) */
        int down = h <= contact, was = down_before[c] != 0.0;
        ax[c] = down & !was ? nx : ax[c];
        az[c] = down & !was ? nz : az[c];
        double dx = nx - ax[c], dz = nz - az[c]; /* √(dx² + dz²): quality._ground_length's */
        double slide = sqrt(dx * dx + dz * dz);
        slides[c] = down ? np_maximum(slides[c], slide) : slides[c];
        double mx = nx - bx[c], mz = nz - bz[c];
        int skates = down & was & (sqrt(mx * mx + mz * mz) > skate);
        skating[c] += skates ? 1.0 : 0.0;
        down_before[c] = down ? 1.0 : 0.0;
    }
}

/* The largest over the feet of |p_i - 2 p_(i-1) + p_(i-2)|² (frame i >= 2), the squares
 * summed in numpy's order ((x² + y²) + z²). */
INLINE void second_differences(Block *B, Py_ssize_t i, Py_ssize_t n)
{
    double *restrict worst = B->jump2;
    for (Py_ssize_t c = 0; c < n; c++)
        worst[c] = 0.0;
    for (int j = 0; j < 4; j++) {
        const double *restrict now[3], *restrict before[3], *restrict first[3];
        for (int k = 0; k < 3; k++) {
            now[k] = B->p[i % 3][k][j];
            before[k] = B->p[(i + 2) % 3][k][j];
            first[k] = B->p[(i + 1) % 3][k][j];
        }
#pragma GCC ivdep
        for (Py_ssize_t c = 0; c < n; c++) {
            double s = 0.0;
            for (int k = 0; k < 3; k++) {
                double d = 2 * before[k][c];
                d = now[k][c] - d;
                d += first[k][c];
                d *= d;
                s = k == 0 ? d : s + d;
            }
            worst[c] = np_maximum(worst[c], s);
        }
    }
}

/* Frame i's worst foot folded into the block's figures over all frames; the skating counts
 * from frame 1, the pop (of frame i - 1) from frame 2. */
INLINE void fold_whole(Block *B, Py_ssize_t i, Py_ssize_t n)
{
    for (Py_ssize_t c = 0; c < n; c++) {
        B->whole[SLIDE][c] = np_maximum(B->whole[SLIDE][c], B->slide[c]);
        B->whole[PENETRATION][c] = np_maximum(B->whole[PENETRATION][c], -B->lowest[c]);
        B->whole[SKATING][c] += i >= 1 ? B->skating[c] : 0.0;
        B->whole[POP][c] = i >= 2 ? np_maximum(B->whole[POP][c], B->jump2[c])
                                  : B->whole[POP][c];
    }
}

/* ... and into each window t (columns of part, T apart) that holds the frame: numpy's
 * max(axis=0, initial=0.0) of where(window, worst, 0.0), in the windows of the block's
 * characters (transitions first[a] … first[a + n] - 1). */
INLINE void fold_windows(const Block *B, Py_ssize_t i, const int64_t *first, Py_ssize_t a,
                         Py_ssize_t n, double *part, const char *windows, Py_ssize_t T)
{
    for (Py_ssize_t c = 0; c < n; c++)
        for (Py_ssize_t t = first[a + c]; t < first[a + c + 1]; t++) {
            int in = windows[i * T + t] != 0;
            AT2(part, SLIDE, t, T) = np_maximum(AT2(part, SLIDE, t, T), in ? B->slide[c] : 0.0);
            AT2(part, PENETRATION, t, T) = np_maximum(AT2(part, PENETRATION, t, T),
                                                      in ? -B->lowest[c] : 0.0);
            if (i >= 1)
                AT2(part, SKATING, t, T) += in ? B->skating[c] : 0.0;
            if (i >= 2)
                AT2(part, POP, t, T) = np_maximum(AT2(part, POP, t, T),
                                                  windows[(i - 1) * T + t] ? B->jump2[c] : 0.0);
        }
}

/* Characters a … a + n - 1 (tips (F, 3, 4, C), legs (4, C)): their figures over all frames
 * (whole, (4, C)) and over their windows (part, (4, T)). */
CLONES static void block(Block *B, const double *tips, const double *legs,
                         const Terrain *ground, const double *heights, const Limits *lim,
                         Py_ssize_t f, double dt, Py_ssize_t a, Py_ssize_t n, Py_ssize_t C,
                         double *whole, double *part, const char *windows,
                         const int64_t *first, Py_ssize_t T)
{
    memset(B, 0, sizeof *B);
    for (Py_ssize_t t = first[a]; t < first[a + n]; t++)
        for (int k = 0; k < FIGURES; k++)
            AT2(part, k, t, T) = 0.0;
    for (Py_ssize_t i = 0; i < f; i++) {
        for (Py_ssize_t c = 0; c < n; c++) {
            B->slide[c] = B->skating[c] = 0.0;
            B->lowest[c] = INFINITY;
        }
        for (int j = 0; j < 4; j++)
            foot_frame(B, tips, legs, ground, heights, lim, i, j, a, n, C);
        if (i >= 2)
            second_differences(B, i, n);
        fold_whole(B, i, n);
        fold_windows(B, i, first, a, n, part, windows, T);
    }
    for (Py_ssize_t c = 0; c < n; c++) {
        for (int k = 0; k < FIGURES; k++)
            AT2(whole, k, a + c, C) = B->whole[k][c];
        finish(whole, a + c, C, dt);
    }
    for (Py_ssize_t t = first[a]; t < first[a + n]; t++)
        finish(part, t, T, dt);
}

/* quality((tips, legs, first, windows, whole, part[, heights]), F, C, T, dt, (contact, skate),
 * terrain_spec): tips (F, 3, 4, C), legs (4, C), the transitions sorted by character
 * (character c's are first[c] … first[c + 1] - 1, first (C + 1,)), their frame masks windows
 * (F, T), and optionally the terrain's height under every tip (F, 4, C; else the terrain is
 * looked up); writes whole (4, C) and part (4, T), FIGURES' rows. */
PyObject *k_quality(PyObject *self, PyObject *args)
{
    (void)self;
    PyObject *arrays, *spec;
    Py_ssize_t f, C, T;
    double dt;
    Limits lim;
    if (!PyArg_ParseTuple(args, "O!nnnd(dd)O!", &PyTuple_Type, &arrays, &f, &C, &T, &dt,
                          &lim.contact, &lim.skate, &PyTuple_Type, &spec))
        return NULL;
    Views v = {.n = 0, .stage = "quality"};
    Terrain ground;
    Py_ssize_t n_arrays = PyTuple_Size(arrays);
    if (f < 0 || C < 0 || T < 0 || (n_arrays != 6 && n_arrays != 7)) {
        PyErr_SetString(PyExc_ValueError, "engine kernel quality: 6 or 7 arrays and sizes >= 0");
        return NULL;
    }
    if (!sizes_ok("quality", C, 1) || !sizes_ok("quality", T, 1) || !sizes_ok("quality", f, C)
        || !sizes_ok("quality", f, T))
        return NULL;
    VIEW(tips, const double, &v, arrays, 0, 'd', f * 12 * C, 0);
    VIEW(legs, const double, &v, arrays, 1, 'd', 4 * C, 0);
    VIEW(first, const int64_t, &v, arrays, 2, 'q', C + 1, 0);
    VIEW(windows, const char, &v, arrays, 3, '?', f * T, 0);
    VIEW(whole, double, &v, arrays, 4, 'd', FIGURES * C, 1);
    VIEW(part, double, &v, arrays, 5, 'd', FIGURES * T, 1);
    const double *heights = NULL; /* (F, 4, C): the terrain under each tip, when given */
    if (n_arrays == 7 && (heights = view(&v, arrays, 6, 'd', f * 4 * C, 0)) == NULL)
        goto fail;
    if (!terrain_of(&v, spec, &ground))
        goto fail;
    for (Py_ssize_t c = 0; c < C; c++)
        if (first[c] < 0 || first[c] > first[c + 1] || first[c + 1] > T) {
            PyErr_SetString(PyExc_ValueError, "engine kernel quality: first must rise from "
                            "0 to at most T");
            goto fail;
        }
    Block *B = PyMem_Malloc(sizeof *B);
    if (B == NULL) {
        PyErr_NoMemory();
        goto fail;
    }
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t a = 0; a < C; a += QB)
        block(B, tips, legs, &ground, heights, &lim, f, dt, a, C - a < QB ? C - a : QB, C,
              whole, part, windows, first, T);
    Py_END_ALLOW_THREADS
    PyMem_Free(B);
    views_release(&v);
    Py_RETURN_NONE;
fail:
    views_release(&v);
    return NULL;
}
