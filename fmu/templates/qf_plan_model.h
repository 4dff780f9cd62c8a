/* A compiled quadflow plan as an FMU model: the backend behind the FMI 2 / FMI 3 glue (qf_glue.h, qf_fmi2.h,
   qf_fmi3.h). Part of the sources `quadflow fmu export DIAGRAM` writes (fmu/plan_wrapper.py).

   Needs, before inclusion: qf_plan.h (the plan's C from runner/compiled/cgen.py: qf_model, qf_init, qf_run, qf_outputs,
   qf_updates, qf_derivatives, qf_zero_crossings, qf_events, qf_next_tick, qf_mask, qf_after, qf_time,
   qf_crossed) and qf_tables.h (sizes, start values, the variable table, qf_apply_params).

   Co-Simulation: doStep runs the plan's own schedule (the same major steps, rates and solver as the compiled
   engine) up to the communication point, which is a forced point of the schedule, as another block's rate
   hit is inside a quadflow diagram: a solver step that would pass it is shortened to land on it, and the
   solver's step grid and the rate groups stay anchored at the start time. Between hits the discrete outputs
   are held, so a communication point off the rates' grid shows the outputs of the last hit. A communication
   point (or start time) off the tick grid refines it: the grid becomes fine enough for the exact rational
   p/q (q <= 1e9) the time's double is (every tick count scaled), so its time is the master's own double.

   Model Exchange: the continuous states are the plan's states X; the discrete rate groups' hits are time
   events (nextEventTime), where event mode runs the major step (outputs and updates of the groups that hit,
   and the jumps); zero-crossing functions are the event indicators, an event applies the block's
   on_zero_crossing; a jump a block would make (a reset, a limit) at a completed integrator step asks for event
   mode. Blocks that update a discrete state at every major step of the diagram's own solver (continuous
   sample time) update it at every completed integrator step and event. Between events the discrete outputs
   are held. */
#ifndef QF_PLAN_MODEL_H
#define QF_PLAN_MODEL_H

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { QF_OK = 0, QF_WARNING = 1, QF_DISCARD = 2, QF_ERROR = 3, QF_FATAL = 4 };
enum { QF_INSTANTIATED, QF_INIT, QF_EVENT, QF_CONTINUOUS, QF_STEP, QF_TERMINATED, QF_FAILED };
/* where a variable lives (QF_K_*) and its causality (QF_C_*): enums of qf_tables.h */
#define QF_K_INF ((int64_t)1 << 60)

typedef struct {
    qf_model m;
    double S[QF_NS], X[QF_NXA], D[QF_ND], P[QF_NP];
    double Y[QF_NXA], K[QF_NK], XA[QF_NXA], XB[QF_NXA], Z0[QF_NZA], Z1[QF_NZA];
    double logbuf[2 * QF_LOGW], evbuf[QF_EVCAP * (1 + QF_NZ)];
    double *noise[1];
    int64_t noise_pos[1], noise_len[1];
    int64_t sched[6 + 3 * QF_NG];
    double solv[6];
    double pv[QF_NPVA];     /* the parameters' values, as set */
    double dx[QF_NXA], z[QF_NZA], zprev[QF_NZA];
    double time;            /* the FMU's time */
    int64_t next_hit;       /* Model Exchange: the tick of the next time event (-1: none) */
    int dirty;              /* inputs, states or time changed since the outputs were computed */
    int mode, cs, warned;
    void *instance;         /* the glue's instance, for qf_log */
} Model;

static void qf_log(Model *M, int status, const char *fmt, ...);
static void qf_apply_params(Model *M, int init);     /* qf_params.h */
static int qf_check_bounds(Model *M);                 /* qf_params.h */

/* the model's pointers into itself (after a reset and after a state is restored or deserialized) */
static void qf_bind(Model *M) {
    qf_model *m = &M->m;
    m->S = M->S; m->X = M->X; m->D = M->D; m->P = M->P;
    m->Y = M->Y; m->K = M->K; m->XA = M->XA; m->XB = M->XB; m->Z0 = M->Z0; m->Z1 = M->Z1;
    m->log = M->logbuf; m->log_cap = 2;
    m->ev = M->evbuf; m->ev_cap = QF_EVCAP;
    m->noise = M->noise; m->noise_pos = M->noise_pos; m->noise_len = M->noise_len;
    m->sched = M->sched; m->solv = M->solv;
}

static void qf_reset(Model *M) {
    void *instance = M->instance;
    int cs = M->cs;
    memset(M, 0, sizeof *M);
    M->instance = instance;
    M->cs = cs;
    memcpy(M->P, QF_P_START, sizeof M->P);
    memcpy(M->D, QF_D_START, sizeof M->D);
    memcpy(M->X, QF_X_START, sizeof M->X);
    memcpy(M->pv, QF_PV_START, sizeof M->pv);
    qf_bind(M);
    M->next_hit = -1;
    M->dirty = 1;
    M->mode = QF_INSTANTIATED;
}

static int qf_check_params(Model *M) {
    for (int i = 0; i < QF_NPV; i++)
        if (!isfinite(M->pv[i])) {
            qf_log(M, QF_ERROR, "a parameter is not finite (%g): element %d of the parameters", M->pv[i], i);
            return 0;
        }
    return qf_check_bounds(M);
}

/* p/q with q <= 1e9 and p / q == t in double arithmetic (continued fractions); 0 if there is none */
static int qf_rational(double t, int64_t *p, int64_t *q) {
    double x = fabs(t);
    int64_t h0 = 0, h1 = 1, k0 = 1, k1 = 0;
    for (int i = 0; i < 64; i++) {
        double a = floor(x);
        if (a > 9e15) break;
        int64_t ai = (int64_t)a, h2 = ai * h1 + h0, k2 = ai * k1 + k0;
        if (k2 > 1000000000LL || h2 > ((int64_t)1 << 53)) break;
        h0 = h1; h1 = h2; k0 = k1; k1 = k2;
        if ((double)h1 / (double)k1 == fabs(t)) {
            *p = t < 0 ? -h1 : h1;
            *q = k1;
            return 1;
        }
        double frac = x - a;
        if (frac <= 0.0) break;
        x = 1.0 / frac;
    }
    return 0;
}

static int64_t qf_gcd(int64_t a, int64_t b) {
    while (b) { int64_t r = a % b; a = b; b = r; }
    return a < 0 ? -a : a;
}

/* the tick of time t, the tick grid refined (every tick count scaled) if t is not on it: 1 on success, 0 when
   t has no rational form the tick arithmetic can hold (then *k is the nearest tick) */
static int qf_tick_of(Model *M, double t, int64_t *k) {
    qf_model *m = &M->m;
    int64_t p, q, D = M->sched[5];
    if (qf_rational(t, &p, &q)) {
        int64_t f = q / qf_gcd(q, D);
        if (f > 1 && (double)D * (double)f * (fabs(t) + 1.0) < 4.0e15) {
            int64_t *s = M->sched;
            m->k *= f;
            s[0] *= f;
            if (s[1] != QF_K_INF) s[1] *= f;
            s[2] *= f;
            s[5] = D * f;
            for (int g = 0; g < QF_NG; g++) {
                s[6 + 3 * g] *= f;
                s[7 + 3 * g] *= f;
                s[8 + 3 * g] *= f;
            }
            if (M->next_hit >= 0) M->next_hit *= f;
            D *= f;
        }
        if (D % q == 0) {
            *k = p * (D / q);
            return 1;
        }
    }
    *k = (int64_t)llround(t * (double)D);
    return 0;
}

/* the first hit of any rate group after tick k (>= k when inclusive), or -1 */
static int64_t qf_next_hit(const Model *M, int64_t k, int inclusive) {
    int64_t best = -1;
    for (int g = 0; g < QF_NG; g++) {
        const int64_t first = M->sched[6 + 3 * g], period = M->sched[8 + 3 * g];
        int64_t c = inclusive ? (k <= first ? first : first + ((k - first + period - 1) / period) * period)
                              : qf_after(k, first, period);
        if (best < 0 || c < best) best = c;
    }
    return best;
}

static int64_t qf_mask_now(const Model *M) {
    return M->m.at_forced ? qf_mask(&M->m, M->m.k) : 0;
}

/* Model Exchange: outputs, derivatives and event indicators at (time, X) */
static void qf_me_eval(Model *M) {
    if (!M->dirty) return;
    qf_model *m = &M->m;
    qf_outputs(m, M->time, 0);
    if (QF_NSTATES) qf_derivatives(m, M->time, M->X, M->dx, 1);
    if (QF_NZ_FMU) qf_zero_crossings(m, M->time, M->X, M->z);
    M->dirty = 0;
}

/* the end of initialization: parameters applied, the schedule set up at the start time, the constants and the
   outputs at the start computed */
static int qf_start(Model *M) {
    qf_model *m = &M->m;
    if (!qf_check_params(M)) return QF_ERROR;
    qf_apply_params(M, 1);
    int64_t s[6] = {0, QF_K_INF, QF_STEP_TICKS, 0, 1, QF_BASE_DEN};
    memcpy(M->sched, s, sizeof s);
    for (int g = 0; g < QF_NG; g++) {
        M->sched[6 + 3 * g] = QF_GROUPS[2 * g];
        M->sched[7 + 3 * g] = QF_GROUPS[2 * g];
        M->sched[8 + 3 * g] = QF_GROUPS[2 * g + 1];
    }
    M->next_hit = -1;
    m->k = 0;
    int64_t k0;
    if (!qf_tick_of(M, M->time, &k0)) {
        qf_log(M, QF_ERROR, "the start time %.17g s has no exact form p/q (q <= 1e9) on the FMU's tick grid",
               M->time);
        return QF_ERROR;
    }
    M->sched[0] = k0;
    for (int g = 0; g < QF_NG; g++) {
        int64_t off = M->sched[7 + 3 * g], p = M->sched[8 + 3 * g];
        M->sched[6 + 3 * g] = off + (k0 > off ? (k0 - off + p - 1) / p : 0) * p;
    }
    memcpy(M->solv, QF_SOLV, sizeof M->solv);
    m->k = k0;
    m->at_forced = 1;
    m->t = qf_time(m, k0);
    m->h = QF_SOLV[3];
    qf_init(m);
    qf_outputs(m, qf_time(m, k0), qf_mask(m, k0));
    M->next_hit = qf_next_hit(M, k0, 1);
    M->dirty = 1;
    if (!M->cs) {
        qf_me_eval(M);
        memcpy(M->zprev, M->z, sizeof M->z);
    }
    M->dirty = 0;
    return QF_OK;
}

static int qf_run_failed(Model *M, int rc) {
    if (rc == 4)
        qf_log(M, QF_ERROR, "a continuous state became NaN or infinite at t = %.17g s", M->m.t_fail);
    else if (rc == 5)
        qf_log(M, QF_ERROR, "more than 1000 zero crossings in one step (chattering) at t = %.17g s", M->m.t_fail);
    else
        qf_log(M, QF_ERROR, "the plan stopped with code %d", rc);
    return QF_ERROR;
}

/* Co-Simulation: advance from the communication point t by h (see the top of this file) */
static int qf_do_step(Model *M, double t, double h) {
    qf_model *m = &M->m;
    if (!(h >= 0.0) || !isfinite(h)) {
        qf_log(M, QF_ERROR, "doStep: communication step %g s is not >= 0", h);
        return QF_ERROR;
    }
    if (fabs(t - M->time) > 1e-9 * (1.0 + fabs(t))) {
        qf_log(M, QF_ERROR, "doStep: currentCommunicationPoint %.17g is not the FMU's time %.17g", t, M->time);
        return QF_ERROR;
    }
    int64_t target;
    if (!qf_tick_of(M, t + h, &target) && !M->warned &&
        fabs(qf_time(m, target) - (t + h)) > 1e-9 * (1.0 + fabs(t + h))) {   /* more than a master's round-off */
        qf_log(M, QF_WARNING, "doStep: the communication point %.17g s is not representable on the FMU's tick grid "
               "(no p/q with q <= 1e9); rounded to %.17g s", t + h, qf_time(m, target));
        M->warned = 1;
    }
    M->sched[1] = target > m->k ? target : m->k;       /* the communication point: a forced point */
    for (;;) {
        m->log_rows = 0;
        m->ev_rows = 0;
        int rc = qf_run(m, 1000000);
        if (rc == 0) break;                             /* at the communication point, its outputs computed */
        if (rc > 2 && rc != 6) return qf_run_failed(M, rc);
    }
    M->time = t + h;
    M->dirty = 0;
    return QF_OK;
}

/* the values the getters read: in Co-Simulation the outputs at the current tick with the current inputs */
static void qf_refresh(Model *M) {
    if (!M->dirty) return;
    if (M->mode == QF_INSTANTIATED || M->mode == QF_INIT) {
        qf_start(M);          /* the values at the start, as initialization will end with them */
        M->dirty = 0;
    } else if (M->cs) {
        qf_outputs(&M->m, qf_time(&M->m, M->m.k), qf_mask_now(M));
        M->dirty = 0;
    } else {
        qf_me_eval(M);
    }
}

/* Model Exchange event mode: zero-crossing events, then the time event (the major step of the groups that hit)
   or the jumps. Returns whether the continuous states changed. */
static int qf_me_event(Model *M) {
    qf_model *m = &M->m;
    int changed = 0;
    M->dirty = 1;
    qf_me_eval(M);
#if QF_NZ_FMU > 0
    if (M->mode != QF_INIT) {
        int fired[QF_NZA];
        if (qf_crossed(M->zprev, M->z, fired)) {
            qf_events(m, M->time, fired, M->X);
            changed = 1;
        }
    }
#endif
    int64_t mask = 0;
    if (M->next_hit >= 0 && M->time >= qf_time(m, M->next_hit) - 1e-9 * (1.0 + fabs(M->time))) {
        mask = qf_mask(m, M->next_hit);
        m->k = M->next_hit;
        M->next_hit = qf_next_hit(M, m->k, 0);
    }
    qf_outputs(m, M->time, mask);
    if (qf_updates(m, M->time, mask)) changed = 1;
    M->dirty = 1;
    qf_me_eval(M);
    memcpy(M->zprev, M->z, sizeof M->z);
    return changed;
}

/* Model Exchange, a completed integrator step: the major step of the blocks that run at every step of the
   diagram's solver (their discrete updates, e.g. a yaw unwrapping reference or a reset input's last value, are
   made here: the importer's steps stand in for the solver's major steps); 1 if a jump would move the states
   (then nothing is applied and event mode, which applies both, is asked for) */
static int qf_me_completed(Model *M) {
    qf_me_eval(M);
    memcpy(M->zprev, M->z, sizeof M->z);
    if (!QF_HAS_JUMPS && !QF_HAS_MAJOR_UPDATES) return 0;
    double saved_x[QF_NXA], saved_d[QF_ND];
    memcpy(saved_x, M->X, sizeof saved_x);
    memcpy(saved_d, M->D, sizeof saved_d);
    int moved = qf_updates(&M->m, M->time, 0);
    memcpy(M->X, saved_x, sizeof saved_x);
    if (moved) memcpy(M->D, saved_d, sizeof saved_d);
    M->dirty = 1;
    return moved;
}

static double qf_next_event_time(const Model *M) {
    return M->next_hit >= 0 ? qf_time(&M->m, M->next_hit) : 0.0;
}

/* where variable vr's values are, after the values it depends on are brought up to date */
static double *qf_ref(Model *M, unsigned vr, int refresh) {
    const int off = QF_VOFF[vr];
    switch (QF_VKIND[vr]) {
    case QF_K_TIME: return &M->time;
    case QF_K_INPUT: return M->P + off;
    case QF_K_PARAM: return M->pv + off;
    case QF_K_STATE: return M->X + off;
    default: break;
    }
    if (refresh) qf_refresh(M);
    if (QF_VKIND[vr] == QF_K_OUTPUT) return M->S + off;
    return (QF_VKIND[vr] == QF_K_DER ? M->dx : M->z) + off;
}

/* a set of variable vr: inputs always; tunable parameters outside initialization too (fixed ones only before
   the end of initialization); 0 with a message otherwise */
static int qf_settable(Model *M, unsigned vr, const char *func) {
    int c = QF_VCAUS[vr], before = M->mode == QF_INSTANTIATED || M->mode == QF_INIT;
    if (c == QF_C_INPUT || (c == QF_C_TUNABLE && M->mode != QF_CONTINUOUS) || (c == QF_C_FIXED && before))
        return 1;
    qf_log(M, QF_ERROR, "%s: variable '%s' cannot be set %s", func, QF_VNAME[vr],
           c == QF_C_FIXED ? "after initialization (a fixed parameter)" :
           c == QF_C_TUNABLE ? "in continuous-time mode (a tunable parameter: set it in event mode)" :
           "(it is not an input or a parameter)");
    return 0;
}

/* after sets: parameters (checked) reach the plan's values, and the outputs are computed again when read */
static int qf_changed(Model *M, int params) {
    M->dirty = 1;
    if (params && M->mode != QF_INSTANTIATED && M->mode != QF_INIT) {
        if (!qf_check_params(M)) return QF_ERROR;
        qf_apply_params(M, 0);
    }
    return QF_OK;
}

#endif
