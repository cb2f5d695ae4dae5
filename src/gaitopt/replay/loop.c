/* The physics loop of gaitopt replay (replay/simulate.py, _python_loop) in C: the controller
 * (replay/controller.py, Controller.torque), MuJoCo's step, the log rows, the touchdown and the
 * fall and stall checks, for up to `chunk` physics steps per call.
 *
 * It does what the Python loop does, operation for operation and in the same order, so the two
 * give the same numbers to the bit (tests/test_replay.py compares them): no fused multiply-adds
 * (gcc gets -ffp-contract=off; tcc never fuses), NumPy's NaN-propagating maximum and minimum,
 * Python's floor division.  MuJoCo's functions come as pointers from the library Python loaded,
 * so this file needs MuJoCo's headers (for mjData's layout) and no link against it.
 */
#include <math.h>
#include <stdint.h>
#include <mujoco/mjdata.h>
#include <mujoco/mjmodel.h>

typedef void (*mj_fn)(const mjModel*, mjData*);

typedef struct {                /* fixed for a replay (ctypes mirror: replay/cloop.py, _Fixed) */
    int n;                      /* actuated joints */
    int mode;                   /* 0 phase, 1 clock, 2 open loop */
    const int *qa, *va, *aa;    /* gaitopt's [x, z, pitch, joints] in qpos / qvel; joints in ctrl */
    const double *tab[2];       /* reference table rows (even, odd steps), ncol doubles each */
    int ncol, nm1;
    double x0, dx;              /* the table's first abscissa and spacing (phase or time) */
    const double *kp, *kd, *lo, *hi;   /* gains times the torque scale; torque limits */
    int env_on, fric_on;        /* the drive's envelope (Controller.limits); its friction's tanh term */
    const double *kg, *rw, *vr, *pk, *cf, *bf, *wc;   /* k_t G, R, k_t G V / R, k_t G i_peak, c, b, ω_c */
    double torque_scale, T, p_mid, stall_time, fall_height, base_low;
    double pitch_lo, pitch_hi;  /* the torso's pitch outside [pitch_lo, pitch_hi]: fallen */
    double min_step;            /* s: a touchdown sooner than this after the last is chatter */
    double airborne;            /* m: the landing foot this far off the floor since the step began: airborne */
    int swaps;                  /* the legs swap at a touchdown (0: a hop lands the foot it stood on) */
    int hop_on;                 /* a skip: the stance foot lands again within the step */
    double hop_x;               /* m: where the plan puts it then (the phase's origin moves by its landing less this) */
    double hop_height, hop_min; /* m off the floor: in its hop; s into the step: the soonest it lands */
    const double *noise;        /* nmax x n joint-angle noise, or NULL */
    int push_on, torso;
    double push_t0, push_t1, push_f;
    int fsite[2], fbody[2];     /* the two feet's sites and bodies */
    const int *seg;             /* sites that must not touch the ground */
    int nseg, steps, nmax;
    mj_fn step, rne_post;
} Fixed;

typedef struct {                /* carried between calls (ctypes mirror: _State) */
    int64_t i, k, odd, swing, pending, ntd, aloft, hop_due, hop_aloft, hops;
    double stance_x, t_step0;
} State;

typedef struct {                /* the log rows (ctypes mirror: _Logs); nmax rows each */
    double *t, *q, *v, *vn, *tau, *raw, *p, *qref;
    int64_t *step;
    double *fw, *fp, *fr;       /* per row: 2 x 6, 2 x 3, 2 x 2 */
    double *td_t, *td_x;        /* touchdowns after the first: time, base x */
    int64_t *td_i;
    double *hop_t;              /* a skip's landings of the stance foot within its steps: time */
} Logs;

enum { CHUNK_DONE = 0, PAUSE = 1, END = 2, STEPS = 3, STALLED = 4, FELL_BASE = 5, FELL_SEGMENT = 6,
       FELL_PITCH = 7 };

static double np_maximum(double a, double b) { return (isnan(a) || a >= b) ? a : b; }
static double np_minimum(double a, double b) { return (isnan(a) || a <= b) ? a : b; }

/* Python's float floor division a // b (Objects/floatobject.c, float_divmod) */
static double py_floordiv(double vx, double wx) {
    double mod = fmod(vx, wx), div = (vx - mod) / wx, floordiv;
    if (mod) {
        if ((wx < 0) != (mod < 0)) div -= 1.0;
    }
    if (div) {
        floordiv = floor(div);
        if (div - floordiv > 0.5) floordiv += 1.0;
    } else {
        floordiv = copysign(0.0, vx / wx);
    }
    return floordiv;
}

/* Controller.torque: tau (clipped) and raw (before clipping) for measured q (joints), v (all) */
static void torque(const Fixed *F, const double *qj, const double *v, double p, double tc, int odd,
                   double *tau, double *raw, double *qref) {
    const int n = F->n;
    const double *tab = F->tab[odd ? 1 : 0];
    double u = ((F->mode == 0 ? p : tc) - F->x0) / F->dx;
    const double *r0, *r1 = 0;
    double f = 0.0;
    if (u <= 0.0) r0 = tab;
    else if (u >= F->nm1) r0 = tab + (int64_t)F->nm1 * F->ncol;
    else {
        int64_t i = (int64_t)u;
        f = u - (double)i;
        r0 = tab + i * F->ncol;
        r1 = r0 + F->ncol;
    }
#define ROW(c) (r1 ? r0[c] * (1.0 - f) + r1[c] * f : r0[c])
    double scale = 0.0;
    if (F->mode == 0) scale = v[0] / ROW(3 * n);
    for (int j = 0; j < n; j++) {
        double q_ref = ROW(j), tau_ff = ROW(2 * n + j), t;
        qref[j] = q_ref;
        if (F->mode == 2) {
            t = tau_ff * F->torque_scale;
        } else {
            double v_ref = ROW(n + j);
            if (F->mode == 0) v_ref = v_ref * scale;
            t = tau_ff * F->torque_scale + F->kp[j] * (q_ref - qj[j]) + F->kd[j] * (v_ref - v[3 + j]);
        }
        raw[j] = t;
        double lo = F->lo[j], hi = F->hi[j];
        if (F->env_on) {        /* Controller.limits, operation for operation */
            double w = v[3 + j], tf;
            if (F->fric_on) tf = F->cf[j] * tanh(w / F->wc[j]) + F->bf[j] * w;
            else tf = F->bf[j] * w;
            double base = F->kg[j] * (F->kg[j] * w) / F->rw[j];
            double hie = np_minimum(F->vr[j] - base, F->pk[j]) - tf;
            double loe = np_maximum(-F->vr[j] - base, -F->pk[j]) - tf;
            lo = np_maximum(lo, loe);
            hi = np_minimum(hi, hie);
        }
        tau[j] = np_minimum(np_maximum(t, lo), hi);
    }
#undef ROW
}

int gaitopt_replay_run(const mjModel *m, mjData *d, const Fixed *F, State *S, Logs *L, int64_t chunk,
                       double pause_at) {
    const int n = F->n, nn = 3 + n;
    int64_t stop = S->i + chunk;
    double qm[64];
    if (n > 61) return -1;
    for (;;) {
        int64_t i = S->i;
        double *q = L->q + i * nn, *v = L->v + i * nn;
        if (!S->pending) {
            if (i >= F->nmax - 1) return END;
            if (i >= stop) return CHUNK_DONE;
            double t = d->time;
            for (int a = 0; a < nn; a++) { q[a] = d->qpos[F->qa[a]]; v[a] = d->qvel[F->va[a]]; }
            double p = q[0] - S->stance_x, tc;
            int odd_c;
            if (F->mode == 0) {
                tc = t - S->t_step0;
                odd_c = (int)S->odd;
            } else {
                double kc = py_floordiv(t + 1e-9, F->T);
                tc = t - kc * F->T;
                odd_c = fmod(kc, 2.0) != 0.0 && F->swaps;
            }
            const double *qj = q + 3;
            if (F->noise) {
                for (int j = 0; j < n; j++) qm[j] = q[3 + j] + F->noise[i * n + j];
                qj = qm;
            }
            double *tau = L->tau + i * n;
            torque(F, qj, v, p, tc, odd_c, tau, L->raw + i * n, L->qref + i * n);
            for (int j = 0; j < n; j++) d->ctrl[F->aa[j]] = tau[j];
            if (F->push_on)
                d->xfrc_applied[6 * F->torso] = (F->push_t0 <= t && t < F->push_t1) ? F->push_f : 0.0;
            L->t[i] = t;
            L->p[i] = p;
            L->step[i] = S->k;
            if (t + 1e-12 >= pause_at) {    /* a video frame of this state, then the step */
                S->pending = 1;
                return PAUSE;
            }
        }
        S->pending = 0;
        F->step(m, d);
        /* kinematics and contact forces of time t (the step's start), qpos/qvel of t + dt */
        F->rne_post(m, d);
        for (int e = 0; e < 2; e++) {
            for (int c = 0; c < 6; c++) L->fw[i * 12 + e * 6 + c] = d->cfrc_ext[6 * F->fbody[e] + c];
            for (int c = 0; c < 3; c++) L->fp[i * 6 + e * 3 + c] = d->site_xpos[3 * F->fsite[e] + c];
            L->fr[i * 4 + e * 2] = d->site_xmat[9 * F->fsite[e]];
            L->fr[i * 4 + e * 2 + 1] = d->site_xmat[9 * F->fsite[e] + 2];
        }
        for (int a = 0; a < nn; a++) L->vn[i * nn + a] = d->qvel[F->va[a]];
        S->i = ++i;
        if (S->hop_due) {       /* a skip's stance foot landing again: the phase's new origin */
            int st = F->fsite[1 - S->swing];
            double z_stance = d->site_xpos[3 * st + 2];
            if (z_stance > F->hop_height) {
                S->hop_aloft = 1;
            } else if (S->hop_aloft && z_stance <= 0.0 && L->t[i - 1] - S->t_step0 >= F->hop_min) {
                S->stance_x = d->site_xpos[3 * st] - F->hop_x;
                S->hop_due = 0;
                L->hop_t[S->hops] = L->t[i - 1];
                S->hops += 1;
            }
        }
        int sw = F->fsite[S->swing];
        double z_swing = d->site_xpos[3 * sw + 2];
        if (z_swing > F->airborne) {
            S->aloft = 1;
        } else if (S->aloft && z_swing <= 0.0 && (d->qpos[F->qa[0]] - S->stance_x) > F->p_mid
                   && L->t[i - 1] - S->t_step0 >= F->min_step) {
            S->k += 1;
            S->aloft = 0;
            S->stance_x = d->site_xpos[3 * sw];
            S->hop_due = F->hop_on;
            S->hop_aloft = 0;
            if (F->swaps) {
                S->odd = !S->odd;
                S->swing = 1 - S->swing;
            }
            S->t_step0 = L->t[i - 1];
            L->td_t[S->ntd] = S->t_step0;
            L->td_x[S->ntd] = L->q[(i - 1) * nn];
            L->td_i[S->ntd] = i - 1;
            S->ntd += 1;
            if (S->k >= F->steps) return STEPS;
        }
        if (i % 10 == 0) {
            if (d->time - S->t_step0 > F->stall_time) return STALLED;
            double zb = d->qpos[F->qa[1]], zmin = INFINITY;
            for (int s = 0; s < F->nseg; s++) {
                double z = d->site_xpos[3 * F->seg[s] + 2];
                if (isnan(z)) { zmin = z; break; }
                if (z < zmin) zmin = z;
            }
            if (zmin < F->fall_height || zb < F->base_low || !isfinite(zb))
                return zb < F->base_low ? FELL_BASE : FELL_SEGMENT;
            double pb = d->qpos[F->qa[2]];
            if (!(F->pitch_lo <= pb && pb <= F->pitch_hi)) return FELL_PITCH;
        }
    }
}
