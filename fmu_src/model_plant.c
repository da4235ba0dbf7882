/* The StewartPneumatic plant as a model unit (issue 19): its FMU state, its variables through
 * the table generated from modelDescription.xml, initialisation, Model Exchange evaluation, the
 * Co-Simulation step, FMU-state checks and serialization, and directional derivatives, behind
 * the model API of fmi/fmu_model.h. No FMI types: the FMI 2.0 and 3.0 layers (fmi/) serve it.
 * The physics is physics.c, the embedded integrators integrator.c. No global mutable state:
 * everything an instance needs is in its Plant struct. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_layer.h"
#include "fmu_model.h"
#include "integrator.h"
#include "linalg.h"
#include "model_vars.h"
#include "physics.h"

/* Everything that makes up the FMU state (a snapshot copies it whole; serialization writes it
 * field by field). No pointers in here. */
typedef struct {
    FM_Core core; /* mode and time */

    SP_Params P;
    SP_IntParams IP;
    SP_Inputs in;
    SP_Modes M; /* discrete state of the hybrid model */
    SP_Geometry G;
    double x[SP_NSTATES];
    SP_FKCache fk;

    int init_valid; /* x holds the initial state of the current parameters and inputs */
    int ev_valid;   /* ev/ev_status are those of the current x and inputs */
    SP_Status ev_status;
    SP_Eval ev;
    SP_Msg ev_msg;

    int joint_excursion[SP_NLEGS], stop_excursion[SP_NLEGS];
    /* when leg i's current joint excursion was first seen (an accepted state's time); kept by FMU
     * states in memory, not serialized: a deserialized state's excursions date from its time */
    double joint_since[SP_NLEGS];
    /* the last accepted state's time, pose and largest joint angle per leg (check_excursions),
     * for the reason of an end (end_diagnosis); accepted_t < 0: none yet */
    double accepted_t, accepted_pose[6], accepted_theta[SP_NLEGS];
    SP_SolverParams solver; /* Co-Simulation: solver settings (tunable) */
    int cs_method;          /* Co-Simulation: cs.method (SP_CSMethod, tunable) */
    SP_Carry carry;         /* Co-Simulation: what a step hands to the next (integrator.h) */
} State;

typedef struct {
    State st;
    const FM_Host *host;
    int type;
    SP_Integrator *integ; /* Co-Simulation only */
    /* Co-Simulation: the trajectory reached the end of the model's domain (docs/model.md 11);
     * the simulation is over until the state is set back (an FMU state) or reset */
    int terminated;
    /* cs.rtol / cs.atol set by the user since instantiation or reset: the experiment's tolerance
     * does not replace them, whichever comes first (FMI 2.0 sets up the experiment before the
     * start values, FMI 3.0 at fmi3EnterInitializationMode, after them) */
    int rtol_set, atol_set;
} Plant;

#define LOG(S, status, cat, ...) fm_log((S)->host, (status), (cat), __VA_ARGS__)
#define FAIL(S, status, fn, ...) fm_fail((S)->host, (status), (fn), __VA_ARGS__)

/* The checks of a value a user sets, shared by the setters and the validation of an FMU state:
 * 0 if value may be the value of v, otherwise msg says why. */
static int check_real_value(const SP_Var *v, double value, SP_Msg *msg) {
    if (!isfinite(value)) {
        snprintf(msg->text, sizeof msg->text, "value %g for %s is not finite; not applied", value, v->name);
        return -1;
    }
    if (v->kind == SP_VK_SPARAM && (v->pos == offsetof(SP_SolverParams, h_max) ? !(value >= 0)
                                                                                : !(value > 0 && value < 1))) {
        snprintf(msg->text, sizeof msg->text, "invalid parameter %s: %g is out of range; not applied", v->name,
                 value);
        return -1;
    }
    return 0;
}

/* Continuous states, as set_states accepts them: finite. */
static int check_states(const double x[SP_NSTATES], SP_Msg *msg) {
    for (int k = 0; k < SP_NSTATES; k++)
        if (!isfinite(x[k])) {
            snprintf(msg->text, sizeof msg->text, "state leg[%d].%s = %g is not finite; not applied",
                     k / SP_NPL + 1, SP_STATE_NAMES[k % SP_NPL], x[k]);
            return -1;
        }
    return 0;
}

/* ---- model state ------------------------------------------------------------------------- */

static void set_start_values(Plant *S) {
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++) {
        const SP_Var *v = &SP_VARS[k];
        if (v->kind == SP_VK_PARAM) *(double *)((char *)&S->st.P + v->pos) = v->start;
        if (v->kind == SP_VK_IPARAM) *(int *)((char *)&S->st.IP + v->pos) = (int)v->start;
        if (v->kind == SP_VK_SPARAM) *(double *)((char *)&S->st.solver + v->pos) = v->start;
        if (v->kind == SP_VK_INPUT) *(double *)((char *)&S->st.in + v->pos) = v->start;
        if (v->kind == SP_VK_CSMETHOD) S->st.cs_method = (int)v->start;
    }
    sp_carry_init(&S->st.carry);
    memset(S->st.x, 0, sizeof S->st.x);
    memset(&S->st.M, 0, sizeof S->st.M);
    S->st.fk.valid = 0;
    S->st.init_valid = 0;
    S->st.ev_valid = 0;
    memset(S->st.joint_excursion, 0, sizeof S->st.joint_excursion);
    memset(S->st.stop_excursion, 0, sizeof S->st.stop_excursion);
    for (int i = 0; i < SP_NLEGS; i++) S->st.joint_since[i] = 0.0;
    S->st.accepted_t = -1.0;
    S->terminated = 0;
    S->rtol_set = S->atol_set = 0;
}

static const SP_Var *find_var(unsigned vr) {
    size_t lo = 0, hi = SP_NUMBER_OF_VARIABLES;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (SP_VARS[mid].vr == vr) return &SP_VARS[mid];
        if (SP_VARS[mid].vr < vr) lo = mid + 1;
        else hi = mid;
    }
    return NULL;
}

/* In initialization mode the states follow from the parameters (docs/model.md section 10). */
static int ensure_initial(Plant *S, const char *fn) {
    if (S->st.core.mode != FM_INIT || S->st.init_valid) return FC_OK;
    SP_Msg msg;
    if (sp_check_params(&S->st.P, &msg) != SP_OK || sp_check_int_params(&S->st.IP, &msg) != SP_OK)
        return FAIL(S, FC_ERROR, fn, "%s", msg.text);
    sp_geometry(&S->st.P, &S->st.G);
    S->st.fk.valid = 0;
    if (sp_initial_state(&S->st.P, &S->st.IP, &S->st.G, &S->st.in, S->st.x, &S->st.fk, &msg) != SP_OK)
        return FAIL(S, FC_ERROR, fn, "%s", msg.text);
    SP_JointKin jk; /* the joints at pose0 (a copy of the warm start: the evaluations' stays as it was) */
    SP_FKCache fk = S->st.fk;
    const int joints = S->st.IP.jointModel == SP_JOINT_STOPS;
    if (joints && sp_joint_kin(&S->st.P, &S->st.G, S->st.x, &fk, &jk, &msg) != SP_OK)
        return FAIL(S, FC_ERROR, fn, "pose0: %s", msg.text);
    sp_initial_modes(&S->st.P, &S->st.IP, &S->st.G, S->st.x, joints ? &jk : NULL, &S->st.M);
    S->st.init_valid = 1;
    S->st.ev_valid = 0;
    return FC_OK;
}

static void end_diagnosis(const Plant *S, char *out, size_t cap);

/* Evaluates derivatives and outputs at the current state and inputs, once per change. */
static int ensure_eval(Plant *S, const char *fn) {
    int st = ensure_initial(S, fn);
    if (st != FC_OK) return st;
    if (!S->st.ev_valid) {
        S->st.ev_status = sp_eval(&S->st.P, &S->st.IP, &S->st.G, &S->st.M, &S->st.in, S->st.x, &S->st.fk,
                                  &S->st.ev, &S->st.ev_msg);
        S->st.ev_valid = 1;
    }
    if (S->st.ev_status == SP_FK_FAIL || S->st.ev_status == SP_SINGULAR) { /* the edge of the workspace */
        char why[400];
        end_diagnosis(S, why, sizeof why);
        return FAIL(S, FC_DISCARD, fn, "%.400s%s", S->st.ev_msg.text, why);
    }
    if (S->st.ev_status != SP_OK) return FAIL(S, FC_DISCARD, fn, "%s", S->st.ev_msg.text);
    return FC_OK;
}

/* Warnings once per excursion beyond a joint-angle limit or into an end stop (accepted states). */
static void check_excursions(Plant *S) {
    if (!S->st.ev_valid || S->st.ev_status != SP_OK) return;
    const double stroke = S->st.P.d_max - S->st.P.d_min;
    S->st.accepted_t = S->st.core.time;
    memcpy(S->st.accepted_pose, S->st.ev.out.pose, sizeof S->st.accepted_pose);
    for (int i = 0; i < SP_NLEGS; i++) {
        double tA = S->st.ev.out.theta_A[i], tB = S->st.ev.out.theta_B[i];
        S->st.accepted_theta[i] = fmax(tA, tB);
        int joint = tA > S->st.P.theta_A_max || tB > S->st.P.theta_B_max;
        if (joint && !S->st.joint_excursion[i]) S->st.joint_since[i] = S->st.core.time;
        /* jointModel = free: a warning; with the stops a contact is an event (logEvents) */
        if (joint && !S->st.joint_excursion[i] && S->st.IP.jointModel == SP_JOINT_FREE)
            LOG(S, FC_WARNING, FC_LOG_WARNING,
                "t = %g s: leg %d joint angle beyond its limit (theta_A = %.4g rad, theta_A_max = "
                "%.4g rad; theta_B = %.4g rad, theta_B_max = %.4g rad)",
                S->st.core.time, i + 1, tA, S->st.P.theta_A_max, tB, S->st.P.theta_B_max);
        S->st.joint_excursion[i] = joint;
        double xp = S->st.x[SP_IDX(i, SP_K_X_POS)];
        int stop = xp < 0 || xp > stroke;
        if (stop && !S->st.stop_excursion[i])
            LOG(S, FC_WARNING, FC_LOG_WARNING, "t = %g s: leg %d piston at its %s end stop (x_pos = %.6g m, stroke = %.6g m)",
                S->st.core.time, i + 1, xp < 0 ? "lower" : "upper", xp, stroke);
        S->st.stop_excursion[i] = stop;
    }
}

/* What a clean end adds to its reason (docs/model.md 11): how close the last accepted pose is to a
 * singularity of the mechanism, cond1(J) of the leg Jacobian there beside its value at pose0, and
 * which joints are beyond their angle limits since when. The model has no joint stops: a
 * trajectory driven there (a diverging controller) meets the edge of the workspace, where forward
 * kinematics stops converging. Empty before the first accepted state. */
static void end_diagnosis(const Plant *S, char *out, size_t cap) {
    out[0] = '\0';
    if (S->st.accepted_t < 0) return;
    SP_Kin K, K0;
    const double *q = S->st.accepted_pose;
    sp_ik(&S->st.G, q, &K);
    sp_ik(&S->st.G, S->st.P.pose0, &K0);
    int n = snprintf(out, cap, "; the last accepted pose (t = %.9g s: %.4g, %.4g, %.4g m, %.4g, %.4g, %.4g rad) "
                     "has cond1(J) = %.3g (%.3g at pose0)", S->st.accepted_t, q[0], q[1], q[2], q[3], q[4], q[5],
                     sp_cond1_6((const double(*)[6])K.J), sp_cond1_6((const double(*)[6])K0.J));
    double worst = 0.0;
    int any = 0;
    const int stops = S->st.IP.jointModel == SP_JOINT_STOPS;
    for (int i = 0; i < SP_NLEGS && n > 0 && (size_t)n < cap; i++) {
        if (!S->st.joint_excursion[i]) continue;
        worst = fmax(worst, S->st.accepted_theta[i]);
        const int a = S->st.M.joint_A[i], b = S->st.M.joint_B[i];
        n += snprintf(out + n, cap - (size_t)n, "%s %d (%ssince t = %.4g s)",
                      any ? "," : stops ? "; joints on their stops: legs" : "; joints beyond their limits: legs", i + 1,
                      !stops ? "" : a && b ? "base and platform, " : a ? "base, " : b ? "platform, " : "",
                      S->st.joint_since[i]);
        any = 1;
    }
    if (n > 0 && (size_t)n < cap)
        snprintf(out + n, cap - (size_t)n,
                 any ? "; largest angle %.3g rad (limits %.3g, %.3g rad)"
                     : stops ? "; no joint on its stop" : "; no joint beyond its limit",
                 worst, S->st.P.theta_A_max, S->st.P.theta_B_max);
}

/* ---- lifecycle --------------------------------------------------------------------------- */

static void *instantiate(int type, const FM_Host *host, char *why, size_t cap) {
    Plant *S = (Plant *)calloc(1, sizeof(Plant));
    if (!S) {
        snprintf(why, cap, "out of memory");
        return NULL;
    }
    S->host = host;
    S->type = type;
    if (type == FC_CO_SIMULATION) {
        SP_Msg msg;
        if (sp_integrator_new(&S->integ, &msg) != SP_OK) {
            snprintf(why, cap, "could not set up the integrator");
            free(S);
            return NULL;
        }
    }
    set_start_values(S);
    return S;
}

static void free_instance(void *m) {
    Plant *S = (Plant *)m;
    sp_integrator_free(S->integ);
    free(S);
}

static void *state_of(void *m) { return &((Plant *)m)->st; }
static void reset(void *m) { set_start_values((Plant *)m); }

/* Co-Simulation: the master's tolerance becomes the embedded solver's, unless the user set
 * cs.rtol or cs.atol (before or after: those win). Model Exchange: the importer's solver has its
 * own. */
static int set_tolerance(void *m, const char *fn, double tolerance) {
    Plant *S = (Plant *)m;
    if (S->type != FC_CO_SIMULATION) return FC_OK;
    if (!(tolerance > 0 && tolerance < 1)) return FAIL(S, FC_ERROR, fn, "tolerance %g must lie in (0, 1)", tolerance);
    if (!S->rtol_set) S->st.solver.rtol = tolerance;
    if (!S->atol_set) S->st.solver.atol = tolerance;
    return FC_OK;
}

static void enter_initialization(void *m) { ((Plant *)m)->st.init_valid = 0; }

static int exit_initialization(void *m, const char *fn) {
    Plant *S = (Plant *)m;
    int st = ensure_eval(S, fn);
    if (st != FC_OK) return FC_ERROR;
    SP_Msg warn;
    if (sp_envelope_warning(&S->st.P, &S->st.IP, S->st.x, &warn)) LOG(S, FC_WARNING, FC_LOG_WARNING, "%s: %s", fn, warn.text);
    LOG(S, FC_OK, FC_LOG_EVENTS, "initialised at rest at pose0 (%g, %g, %g, %g, %g, %g)", S->st.P.pose0[0],
        S->st.P.pose0[1], S->st.P.pose0[2], S->st.P.pose0[3], S->st.P.pose0[4], S->st.P.pose0[5]);
    check_excursions(S);
    return FC_OK;
}

/* ---- variables --------------------------------------------------------------------------- */

static int get_float64(void *m, const char *fn, const unsigned vr[], size_t nvr, double value[]) {
    Plant *S = (Plant *)m;
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (!v) return FAIL(S, FC_ERROR, fn, "unknown value reference %u", vr[k]);
        int st;
        switch (v->kind) {
        case SP_VK_PARAM: value[k] = *(const double *)((const char *)&S->st.P + v->pos); break;
        case SP_VK_INPUT: value[k] = *(const double *)((const char *)&S->st.in + v->pos); break;
        case SP_VK_SPARAM: value[k] = *(const double *)((const char *)&S->st.solver + v->pos); break;
        case SP_VK_STATE:
            if ((st = ensure_initial(S, fn)) != FC_OK) return st;
            value[k] = S->st.x[v->pos];
            /* a stuck piston's velocity is exactly 0 (the state may carry solver rounding) */
            if (v->pos % SP_NPL == SP_K_X_POS_DOT && S->st.IP.frictionModel == SP_FRICTION_STICK_SLIP &&
                S->st.M.slip[v->pos / SP_NPL] == 0)
                value[k] = 0.0;
            break;
        case SP_VK_DERIV:
            if ((st = ensure_eval(S, fn)) != FC_OK) return st;
            value[k] = S->st.ev.dx[v->pos];
            break;
        case SP_VK_OUTPUT:
            if ((st = ensure_eval(S, fn)) != FC_OK) return st;
            value[k] = *(const double *)((const char *)&S->st.ev.out + v->pos);
            break;
        default: return FAIL(S, FC_ERROR, fn, "%s is not a Real variable", v->name);
        }
    }
    return FC_OK;
}

static int before_initialization_ends(const Plant *S) { return (S->st.core.mode & (FM_INSTANTIATED | FM_INIT)) != 0; }

static int set_float64(void *m, const char *fn, const unsigned vr[], size_t nvr, const double value[]) {
    Plant *S = (Plant *)m;
    /* Check everything first, so that a refused call changes nothing. */
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (!v) return FAIL(S, FC_ERROR, fn, "unknown value reference %u", vr[k]);
        if (v->kind == SP_VK_IPARAM || v->kind == SP_VK_STUCK || v->kind == SP_VK_CSMETHOD || v->kind == SP_VK_CSMETHODNUM)
            return FAIL(S, FC_ERROR, fn, "%s is not a Real variable", v->name);
        if (v->kind != SP_VK_PARAM && v->kind != SP_VK_INPUT && v->kind != SP_VK_SPARAM)
            return FAIL(S, FC_ERROR, fn, "%s is calculated by the model and cannot be set", v->name);
        if (v->kind == SP_VK_PARAM && !before_initialization_ends(S))
            return FAIL(S, FC_ERROR, fn, "%s is a fixed parameter: it can only be set before initialization ends",
                        v->name);
        SP_Msg msg;
        if (check_real_value(v, value[k], &msg) != 0) return FAIL(S, FC_ERROR, fn, "%s", msg.text);
    }
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (v->kind == SP_VK_PARAM) *(double *)((char *)&S->st.P + v->pos) = value[k];
        else if (v->kind == SP_VK_SPARAM) {
            *(double *)((char *)&S->st.solver + v->pos) = value[k];
            if (v->pos == offsetof(SP_SolverParams, rtol)) S->rtol_set = 1;
            if (v->pos == offsetof(SP_SolverParams, atol)) S->atol_set = 1;
        }
        else *(double *)((char *)&S->st.in + v->pos) = value[k];
    }
    if (nvr > 0) {
        S->st.ev_valid = 0;
        if (before_initialization_ends(S)) S->st.init_valid = 0;
    }
    return FC_OK;
}

/* The Integer parameters (kind FM_INT_INT32; cs.methodNumber among them) and the cs.method
 * enumeration (FM_INT_ENUM). cs.method and cs.methodNumber are two views of one value (cs_method):
 * an Integer for masters that ignore Enumeration variables (libcosim 0.11.2), setting either sets both. */
static const SP_Var *find_int(Plant *S, const char *fn, unsigned vr, int kind, const char *what) {
    const SP_Var *v = find_var(vr);
    if (!v) FAIL(S, FC_ERROR, fn, "unknown value reference %u", vr);
    else if (v->kind == SP_VK_CSMETHOD && kind != FM_INT_INT32) return v;
    else if ((v->kind == SP_VK_IPARAM || v->kind == SP_VK_CSMETHODNUM) && kind != FM_INT_ENUM) return v;
    else FAIL(S, FC_ERROR, fn, "%s is not an %s variable of this kind", v->name, what);
    return NULL;
}

static int get_int(void *m, const char *fn, int kind, const unsigned vr[], size_t nvr, int value[]) {
    Plant *S = (Plant *)m;
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_int(S, fn, vr[k], kind, kind == FM_INT_ENUM ? "Enumeration" : "Integer");
        if (!v) return FC_ERROR;
        value[k] = (v->kind == SP_VK_CSMETHOD || v->kind == SP_VK_CSMETHODNUM) ? S->st.cs_method
                                                                               : *(const int *)((const char *)&S->st.IP + v->pos);
    }
    return FC_OK;
}

static int set_int(void *m, const char *fn, int kind, const unsigned vr[], size_t nvr, const int value[]) {
    Plant *S = (Plant *)m;
    int n_fixed = 0;
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_int(S, fn, vr[k], kind, kind == FM_INT_ENUM ? "Enumeration" : "Integer parameter");
        if (!v) return FC_ERROR;
        if (v->kind == SP_VK_CSMETHOD || v->kind == SP_VK_CSMETHODNUM) { /* tunable: also between communication steps */
            if (!(value[k] >= SP_CS_METHOD_MIN && value[k] <= SP_CS_METHOD_MAX))
                return FAIL(S, FC_ERROR, fn,
                            "invalid parameter %s: %d is not 1 (auto), 2 (explicit), 3 (implicit) or 4 (bdf); not applied",
                            v->name, value[k]);
            continue;
        }
        n_fixed++;
        if (!before_initialization_ends(S))
            return FAIL(S, FC_ERROR, fn, "%s is a fixed parameter: it can only be set before initialization ends",
                        v->name);
    }
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (v->kind == SP_VK_CSMETHOD || v->kind == SP_VK_CSMETHODNUM) S->st.cs_method = value[k];
        else *(int *)((char *)&S->st.IP + v->pos) = value[k];
    }
    if (n_fixed > 0) {
        S->st.ev_valid = 0;
        S->st.init_valid = 0;
    }
    return FC_OK;
}

static int get_bool(void *m, const char *fn, const unsigned vr[], size_t nvr, int value[]) {
    Plant *S = (Plant *)m;
    if (nvr == 0) return FC_OK; /* an empty call changes nothing and computes nothing */
    int st = ensure_initial(S, fn);
    if (st != FC_OK) return st;
    for (size_t k = 0; k < nvr; k++) {
        const SP_Var *v = find_var(vr[k]);
        if (!v) return FAIL(S, FC_ERROR, fn, "unknown value reference %u", vr[k]);
        if (v->kind != SP_VK_STUCK) return FAIL(S, FC_ERROR, fn, "%s is not a Boolean variable of this kind", v->name);
        value[k] = S->st.IP.frictionModel == SP_FRICTION_STICK_SLIP && S->st.M.slip[v->pos] == 0;
    }
    return FC_OK;
}

static int set_bool(void *m, const char *fn, const unsigned vr[], size_t nvr, const int value[]) {
    Plant *S = (Plant *)m;
    (void)value;
    if (nvr == 0) return FC_OK;
    const SP_Var *v = find_var(vr[0]);
    if (!v) return FAIL(S, FC_ERROR, fn, "unknown value reference %u", vr[0]);
    return FAIL(S, FC_ERROR, fn, "%s is calculated by the model and cannot be set", v->name);
}

/* ---- Model Exchange ---------------------------------------------------------------------- */

static int get_states(void *m, const char *fn, double x[]) {
    Plant *S = (Plant *)m;
    int st = ensure_initial(S, fn);
    if (st != FC_OK) return st;
    memcpy(x, S->st.x, sizeof S->st.x);
    return FC_OK;
}

static int set_states(void *m, const char *fn, const double x[]) {
    Plant *S = (Plant *)m;
    SP_Msg msg;
    if (check_states(x, &msg) != 0) return FAIL(S, FC_ERROR, fn, "%s", msg.text);
    memcpy(S->st.x, x, sizeof S->st.x);
    S->st.ev_valid = 0;
    return FC_OK;
}

static int get_derivatives(void *m, const char *fn, double dx[]) {
    Plant *S = (Plant *)m;
    int st = ensure_eval(S, fn);
    if (st != FC_OK) return st;
    memcpy(dx, S->st.ev.dx, sizeof S->st.ev.dx);
    return FC_OK;
}

static int get_event_indicators(void *m, const char *fn, double z[]) {
    Plant *S = (Plant *)m;
    int st = ensure_eval(S, fn);
    if (st != FC_OK) return st;
    memcpy(z, S->st.ev.z, sizeof S->st.ev.z);
    return FC_OK;
}

/* Logs one mode change of the hybrid model (logEvents). */
static void log_change(void *ctx, double t, const SP_ModeChange *ch) {
    static const char *const KIND[] = {"sticks", "breaks away", "reverses without sticking",
                                       "touches its lower end stop", "leaves its lower end stop",
                                       "touches its upper end stop", "leaves its upper end stop",
                                       "base joint reaches its stop", "base joint leaves its stop",
                                       "platform joint reaches its stop", "platform joint leaves its stop"};
    if (ch->kind >= SP_EV_JOINT_A_ON)
        LOG((Plant *)ctx, FC_OK, FC_LOG_EVENTS, "t = %.9g s: leg %d's %s (joint angle %.6g rad)", t, ch->leg + 1,
            KIND[ch->kind], ch->F_app);
    else
        LOG((Plant *)ctx, FC_OK, FC_LOG_EVENTS, "t = %.9g s: piston of leg %d %s (applied force %.6g N)", t,
            ch->leg + 1, KIND[ch->kind], ch->F_app);
}

/* Logs a switch of method under cs.method = auto (logEvents). */
static void log_switch(void *ctx, double t, int to, long rhs_evals) {
    LOG((Plant *)ctx, FC_OK, FC_LOG_EVENTS,
        to == SP_CS_IMPLICIT
            ? "t = %.9g s: cs.method auto switches to implicit (the explicit step needed %ld model evaluations)"
            : "t = %.9g s: cs.method auto switches back to explicit (after %ld model evaluations in the last implicit step)",
        t, rhs_evals);
}

static int event_update(void *m, const char *fn, FM_EventInfo *info) {
    Plant *S = (Plant *)m;
    /* docs/model.md 7.4: the sweep iterates to a consistent set of modes itself; the joints' flags
     * need the pose and twist at x, the evaluation's */
    SP_ModeChange ch[SP_MAX_CHANGES];
    int states_changed = 0;
    SP_JointKin jk; /* the joints' cosines and rates at x (a copy of the warm start: it stays as it was) */
    int have_jk = 0;
    if (S->st.IP.jointModel == SP_JOINT_STOPS) {
        int st = ensure_initial(S, fn);
        if (st != FC_OK) return st;
        SP_FKCache fk = S->st.fk;
        SP_Msg why;
        /* an x whose pose cannot be solved (the end of its domain, below): the joints' flags stay */
        have_jk = sp_joint_kin(&S->st.P, &S->st.G, S->st.x, &fk, &jk, &why) == SP_OK;
    }
    int n = sp_update_modes(&S->st.P, &S->st.IP, &S->st.G, S->st.x, have_jk ? &jk : NULL, &S->st.M, ch,
                            &states_changed);
    for (int k = 0; k < n && k < SP_MAX_CHANGES; k++) log_change(S, S->st.core.time, &ch[k]);
    if (n > 0 || states_changed) S->st.ev_valid = 0;
    if (sp_domain_indicator(&S->st.P, S->st.x) <= SP_DOMAIN_END_TOL) {
        /* the state event of z_dom: the end of the model's domain (docs/model.md 11) */
        SP_Msg why;
        sp_domain_reason(&S->st.P, &S->st.IP, S->st.x, &why);
        LOG(S, FC_WARNING, FC_LOG_WARNING, "%s: t = %.9g s: %s; the FMU requests the end of the simulation "
            "(terminateSimulation)", fn, S->st.core.time, why.text);
        info->terminate_simulation = 1;
    }
    /* a mode change restarts the importer's integrator as a change of x would: the right-hand side
     * jumps, and an indicator of the new mode may start at exactly 0 (fmusim, for one, restarts
     * CVODE only when told) */
    info->values_changed = states_changed || n > 0;
    return FC_OK;
}

static int completed_integrator_step(void *m, const char *fn, int *enter_event_mode, int *terminate) {
    Plant *S = (Plant *)m;
    *enter_event_mode = 0;
    *terminate = 0;
    int st = ensure_eval(S, fn);
    if (st != FC_OK) return st;
    check_excursions(S);
    return FC_OK;
}

/* ---- Co-Simulation --------------------------------------------------------------------- */

static int do_step(void *m, const char *fn, double t_end, int stop_at_events, FM_StepResult *r) {
    Plant *S = (Plant *)m;
    if (!S->integ) /* cannot happen: only a Co-Simulation instance reaches StepComplete */
        return FAIL(S, FC_ERROR, fn, "not a Co-Simulation instance");
    SP_ModelRef mr = {&S->st.P, &S->st.IP, &S->st.G, &S->st.in, &S->st.M, &S->st.fk, SP_STATE_NOMINALS,
                      log_change, S, log_switch};
    SP_Msg msg;
    SP_StepInfo info;
    SP_MethodParams mp = {S->st.cs_method, {0, 0, 0.0}, stop_at_events};
    sp_work_budget(&S->st.P, &S->st.solver, t_end - S->st.core.time, &mp.budget);
    const SP_Eval *ev0 = (S->st.ev_valid && S->st.ev_status == SP_OK) ? &S->st.ev : NULL;
    const State before = S->st;
    SP_Status ist = sp_integrate(S->integ, &mr, &S->st.solver, &mp, &S->st.carry, ev0, S->st.x, S->st.core.time,
                                 t_end, &info, &msg);
    r->last_time = S->st.core.time;
    if (ist == SP_END) {
        S->terminated = 1; /* no smaller step cures it: a master must stop (docs/model.md 11, 12) */
        r->terminate = 1;
        char why[400];
        end_diagnosis(S, why, sizeof why);
        snprintf(r->reason, sizeof r->reason, "%.*s%s", (int)(sizeof r->reason - 1 - strlen(why)), msg.text, why);
        return FC_DISCARD;
    }
    if (ist != SP_OK)
        return FAIL(S, FC_DISCARD, fn, "step from t = %.9g s by %g s not done, the FMU stays at t = %.9g s: %s",
                    S->st.core.time, t_end - S->st.core.time, S->st.core.time, msg.text);
    S->st.core.time = info.stopped_at_event ? info.t_end : t_end;
    /* at rest nothing changed: a valid evaluation stays valid (same x, modes, inputs); else the
     * integrator's last evaluation if it was at the end point (the same bits as a new one) */
    if (!info.at_rest) {
        S->st.ev_valid = 0;
        if (info.ev_end) {
            S->st.ev = *info.ev_end;
            /* a non-finite indicator: ensure_eval evaluates again and reports it */
            S->st.ev_valid = sp_eval_complete(&S->st.P, &S->st.IP, &S->st.G, &S->st.M, S->st.x, &S->st.ev,
                                              &S->st.ev_msg) == SP_OK;
            S->st.ev_status = SP_OK;
        }
    }
    int st = ensure_eval(S, fn);
    if (st != FC_OK) { /* the end point cannot be evaluated: stay at the start of the step */
        S->st = before;
        r->last_time = S->st.core.time;
        return st;
    }
    check_excursions(S);
    r->event_pending = info.stopped_at_event;
    r->last_time = S->st.core.time;
    return FC_OK;
}

static int terminated(void *m) { return ((Plant *)m)->terminated; }

/* ---- FMU state ---------------------------------------------------------------------------
 * A snapshot copies the whole State (it has no pointers). At a communication point the CS
 * solver holds nothing else (CVODE restarts from x at every step), so a restored state
 * reproduces the following steps bit for bit. Serialization writes the fields one by one in the
 * project's envelope (fmi/fmi_common.h):
 *   "SPFS" | u32 version | u32 length of the whole buffer | i32 interface
 *   | u32 sizes: Real parameters, Integer parameters, inputs, states, legs, solver parameters
 *   | fields (below) | u32 FNV-1a checksum of everything before it
 * A state, set or deserialized, is refused unless every field passes the checks a setter or
 * initialisation applies to it (check_state): the checksum only guards against accidents. */

#define FMUSTATE_MAGIC SP_FMUSTATE_MAGIC /* the chamber unit's (chamber_layout.h) */
/* version 2: valveModel; version 3 (issue 9): + cs.method and the Co-Simulation integrator's
 * carry; version 3 (issue 13): + the interface and the sizes, fields checked; version 4: both.
 * Older buffers are refused with a message naming both versions. */
/* version 5 (issue 28): + the joint stops' contact flags (and the Jacobian's) */
#define FMUSTATE_VERSION 5u

static int is_flag(int v) { return v == 0 || v == 1; }

/* Is st a state this instance can be in? Every field is checked as if a user had set it: the
 * setters' checks for the Real variables and the states, initialisation's parameter checks once
 * initialisation is behind (or cached), and the domains of the discrete fields. Logs the first
 * field that fails, under fn. */
static int check_state(void *m, const char *fn, const void *p) {
    Plant *S = (Plant *)m;
    const State *st = (const State *)p;
    SP_Msg msg;
    const int mode = st->core.mode;
    for (size_t k = 0; k < SP_NUMBER_OF_VARIABLES; k++) {
        const SP_Var *v = &SP_VARS[k];
        const double *val = v->kind == SP_VK_PARAM    ? (const double *)((const char *)&st->P + v->pos)
                            : v->kind == SP_VK_INPUT  ? (const double *)((const char *)&st->in + v->pos)
                            : v->kind == SP_VK_SPARAM ? (const double *)((const char *)&st->solver + v->pos)
                                                      : NULL;
        if (val && check_real_value(v, *val, &msg) != 0) return FAIL(S, FC_ERROR, fn, "FMU state refused: %s", msg.text);
    }
    /* past initialisation the parameters passed the checks of initialisation's end (whatever the
     * initialisation flag says); in initialization mode they did if the states were computed */
    const int initialised = mode != FM_INSTANTIATED && mode != FM_INIT;
    if ((initialised || st->init_valid) &&
        (sp_check_params(&st->P, &msg) != SP_OK || sp_check_int_params(&st->IP, &msg) != SP_OK))
        return FAIL(S, FC_ERROR, fn, "FMU state refused: %s", msg.text);
    if (!is_flag(st->init_valid) || (mode == FM_INSTANTIATED && st->init_valid) || (initialised && !st->init_valid))
        return FAIL(S, FC_ERROR, fn, "FMU state refused: initialisation flag %d does not fit mode %s", st->init_valid,
                    fm_mode_name(mode));
    if (sp_check_modes(&st->M, &msg) != 0) return FAIL(S, FC_ERROR, fn, "FMU state refused: %s", msg.text);
    for (int i = 0; i < SP_NLEGS; i++) {
        if (!is_flag(st->joint_excursion[i]) || !is_flag(st->stop_excursion[i]))
            return FAIL(S, FC_ERROR, fn, "FMU state refused: warning flags of leg %d are %d, %d, not 0 or 1", i + 1,
                        st->joint_excursion[i], st->stop_excursion[i]);
    }
    if (check_states(st->x, &msg) != 0) return FAIL(S, FC_ERROR, fn, "FMU state refused: %s", msg.text);
    if (!is_flag(st->fk.valid) || st->fk.tight != 0)
        return FAIL(S, FC_ERROR, fn, "FMU state refused: forward-kinematics warm-start flags %d, %d are invalid",
                    st->fk.valid, st->fk.tight);
    for (int k = 0; k < 6 && st->fk.valid; k++)
        if (!isfinite(st->fk.pose[k]))
            return FAIL(S, FC_ERROR, fn, "FMU state refused: forward-kinematics warm start pose[%d] = %g is not finite",
                        k, st->fk.pose[k]);
    /* the Co-Simulation method and its carry (also kept, unused, by a Model Exchange instance) */
    if (sp_check_carry(st->cs_method, &st->carry, &msg) != 0)
        return FAIL(S, FC_ERROR, fn, "FMU state refused: %s", msg.text);
    return FC_OK;
}

static void state_restored(void *m) { ((Plant *)m)->terminated = 0; }

#define N_PARAM_DOUBLES (sizeof(SP_Params) / sizeof(double))
#define N_INT_PARAMS (sizeof(SP_IntParams) / sizeof(int))
#define N_INPUTS (sizeof(SP_Inputs) / sizeof(double))
#define N_SOLVER_DOUBLES (sizeof(SP_SolverParams) / sizeof(double))
/* the sizes in the header, in this order */
static const unsigned SIZES[6] = {(unsigned)N_PARAM_DOUBLES, (unsigned)N_INT_PARAMS, (unsigned)N_INPUTS,
                                  SP_NSTATES, SP_NLEGS, (unsigned)N_SOLVER_DOUBLES};
static const char *const SIZE_NAMES[6] = {"Real parameters", "Integer parameters", "inputs",
                                          "states", "legs", "solver parameters"};
static const FC_Format FORMAT = {SP_MODEL_IDENTIFIER, FMUSTATE_MAGIC, FMUSTATE_VERSION, 6, SIZES, SIZE_NAMES};

/* The fields, in format order; the same function writes (dir = 0) and reads (dir = 1). */
static void fields(FC_Bytes *b, void *p, int dir) {
    State *st = (State *)p;
#define F64(v) fc_f64(b, &(v), dir)
#define I32(v) fc_i32(b, &(v), dir)
    I32(st->core.mode);
    F64(st->core.time);
    fc_f64s(b, (double *)&st->P, N_PARAM_DOUBLES, dir);
    int *pip = (int *)&st->IP;
    for (size_t k = 0; k < N_INT_PARAMS; k++) I32(pip[k]);
    fc_f64s(b, (double *)&st->in, N_INPUTS, dir);
    for (int i = 0; i < SP_NLEGS; i++) {
        I32(st->M.slip[i]);
        I32(st->M.lower[i]);
        I32(st->M.upper[i]);
        I32(st->M.joint_A[i]);
        I32(st->M.joint_B[i]);
        I32(st->joint_excursion[i]);
        I32(st->stop_excursion[i]);
    }
    fc_f64s(b, st->x, SP_NSTATES, dir);
    fc_f64s(b, st->fk.pose, 6, dir);
    I32(st->fk.valid);
    I32(st->init_valid);
    fc_f64s(b, (double *)&st->solver, N_SOLVER_DOUBLES, dir);
    /* the Co-Simulation method and what a step hands to the next */
    I32(st->cs_method);
    F64(st->carry.h_next);
    I32(st->carry.active);
    I32(st->carry.hold);
    I32(st->carry.expl_rhs);
    I32(st->carry.backoff);
    I32(st->carry.jac_valid);
    int jac_age = (int)st->carry.jac_age;
    I32(jac_age);
    st->carry.jac_age = jac_age;
    for (int i = 0; i < SP_NLEGS; i++) {
        I32(st->carry.jac_modes.slip[i]);
        I32(st->carry.jac_modes.lower[i]);
        I32(st->carry.jac_modes.upper[i]);
        I32(st->carry.jac_modes.joint_A[i]);
        I32(st->carry.jac_modes.joint_B[i]);
    }
    if (st->carry.jac_valid == 1) /* the cached Jacobian, only if there is one */
        fc_f64s(b, st->carry.J, SP_NSTATES * SP_NSTATES, dir);
    if (dir) { /* not serialized: rebuilt from the pose when needed */
        st->fk.tight = 0;
        st->fk.memo.valid = 0;
    }
#undef F64
#undef I32
}

/* A state read from bytes: in initialization mode the states follow from the parameters and
 * inputs (recomputed, the same values, rather than trusted); the geometry and the evaluation
 * are derived. */
static void after_read(void *m, void *p) {
    (void)m;
    State *st = (State *)p;
    if (st->core.mode == FM_INIT) st->init_valid = 0;
    sp_geometry(&st->P, &st->G);
    st->ev_valid = 0;
    for (int i = 0; i < SP_NLEGS; i++) st->joint_since[i] = st->core.time;
    st->accepted_t = -1.0; /* not serialized: the next accepted state sets it */
}

/* ---- directional derivatives -------------------------------------------------------------
 * Central differences of the physics along the seed direction, in the current discrete modes
 * (no events), with the step scaled by the knowns' nominal values: with scale = max_k |dv_k| /
 * nominal_k, the knowns move by h dv_k / scale, h = 1e-6, so every known moves by at most 1e-6
 * of its nominal, and the quotient is multiplied by scale (the derivative is linear in the seed;
 * a result that overflows is refused with a Discard). Forward kinematics converges to rounding
 * in these evaluations (SP_FKCache.tight), so the quotients are smooth functions of the knowns:
 * truncation error O(h^2) ~ 1e-12 and rounding error ~ eps / 1e-6 ~ 1e-10, relative to the
 * nominal scales. Knowns: states and inputs; unknowns: derivatives, Real outputs and states. */

static int eval_at(Plant *S, const double x[SP_NSTATES], const SP_Inputs *in, SP_FKCache *fk, SP_Eval *ev,
                   const char *fn) {
    SP_Msg msg;
    if (sp_eval(&S->st.P, &S->st.IP, &S->st.G, &S->st.M, in, x, fk, ev, &msg) != SP_OK)
        return FAIL(S, FC_DISCARD, fn, "the model cannot be evaluated at the perturbed point: %s", msg.text);
    return FC_OK;
}

static double unknown_value(const SP_Var *v, const double x[SP_NSTATES], const SP_Eval *ev) {
    if (v->kind == SP_VK_DERIV) return ev->dx[v->pos];
    if (v->kind == SP_VK_STATE) return x[v->pos];
    return *(const double *)((const char *)&ev->out + v->pos);
}

static int directional_derivative(void *m, const char *fn, const unsigned vUnknown_ref[], size_t nUnknown,
                                  const unsigned vKnown_ref[], size_t nKnown, const double dvKnown[],
                                  double dvUnknown[]) {
    Plant *S = (Plant *)m;
    int st = ensure_eval(S, fn);
    if (st != FC_OK) return st;
    double dx[SP_NSTATES] = {0}, scale = 0.0;
    SP_Inputs du;
    memset(&du, 0, sizeof du);
    for (size_t k = 0; k < nKnown; k++) {
        const SP_Var *v = find_var(vKnown_ref[k]);
        if (!v) return FAIL(S, FC_ERROR, fn, "unknown value reference %u", vKnown_ref[k]);
        if (!isfinite(dvKnown[k])) return FAIL(S, FC_ERROR, fn, "seed for %s is not finite", v->name);
        if (v->kind == SP_VK_STATE) dx[v->pos] += dvKnown[k];
        else if (v->kind == SP_VK_INPUT) *(double *)((char *)&du + v->pos) += dvKnown[k];
        else return FAIL(S, FC_ERROR, fn, "%s is not a known (a state or an input)", v->name);
        double r = fabs(dvKnown[k]) / v->nominal;
        if (r > scale) scale = r;
    }
    for (size_t k = 0; k < nUnknown; k++) {
        const SP_Var *v = find_var(vUnknown_ref[k]);
        if (!v) return FAIL(S, FC_ERROR, fn, "unknown value reference %u", vUnknown_ref[k]);
        if (v->kind != SP_VK_DERIV && v->kind != SP_VK_OUTPUT && v->kind != SP_VK_STATE)
            return FAIL(S, FC_ERROR, fn, "%s is not an unknown (a derivative, a Real output or a state)", v->name);
    }
    int seed_ok = isfinite(scale);
    for (int k = 0; k < SP_NSTATES; k++) seed_ok &= isfinite(dx[k]);
    for (size_t k = 0; k < sizeof(SP_Inputs) / sizeof(double); k++) seed_ok &= isfinite(((const double *)&du)[k]);
    if (!seed_ok) /* e.g. 1e308 twice for the same known */
        return FAIL(S, FC_DISCARD, fn, "the seed overflows (its sum per known or its size relative to the "
                    "nominal values is not finite)");
    if (scale == 0.0) { /* zero seed: zero derivative */
        for (size_t k = 0; k < nUnknown; k++) dvUnknown[k] = 0.0;
        return FC_OK;
    }
    const double h = 1e-6;
    double xp[SP_NSTATES], xm[SP_NSTATES];
    SP_Inputs ip = S->st.in, im = S->st.in;
    const double *pu = (const double *)&du;
    double *pp = (double *)&ip, *pm = (double *)&im;
    for (size_t k = 0; k < sizeof(SP_Inputs) / sizeof(double); k++) {
        pp[k] += h * (pu[k] / scale);
        pm[k] -= h * (pu[k] / scale);
    }
    for (int k = 0; k < SP_NSTATES; k++) {
        xp[k] = S->st.x[k] + h * (dx[k] / scale);
        xm[k] = S->st.x[k] - h * (dx[k] / scale);
    }
    SP_FKCache fk = S->st.fk; /* warm start from the current pose, converged to rounding */
    fk.tight = 1;
    SP_Eval *evp = (SP_Eval *)malloc(2 * sizeof(SP_Eval));
    if (!evp) return FAIL(S, FC_ERROR, fn, "out of memory");
    SP_Eval *evm = evp + 1;
    SP_FKCache fk2 = fk;
    st = eval_at(S, xp, &ip, &fk, evp, fn);
    if (st == FC_OK) st = eval_at(S, xm, &im, &fk2, evm, fn);
    for (size_t k = 0; k < nUnknown && st == FC_OK; k++) {
        const SP_Var *v = find_var(vUnknown_ref[k]); /* checked above */
        double d = (unknown_value(v, xp, evp) - unknown_value(v, xm, evm)) / (2 * h) * scale;
        if (!isfinite(d))
            st = FAIL(S, FC_DISCARD, fn, "the directional derivative of %s is not finite (it overflows for "
                      "this seed)", v->name);
        else
            dvUnknown[k] = d;
    }
    free(evp);
    return st;
}

/* ---- the model --------------------------------------------------------------------------- */

const FM_Model FM_THIS_MODEL = {
    .name = SP_MODEL_IDENTIFIER,
    .token = SP_MODEL_GUID,
    .interfaces = FM_HAS_ME | FM_HAS_CS,
    .n_states = SP_NSTATES,
    .n_event_indicators = SP_NEVENTS,
    .state_nominals = SP_STATE_NOMINALS,
    .max_events_per_step = SP_MAX_EVENTS_PER_STEP,
    .instantiate = instantiate,
    .free_instance = free_instance,
    .state = state_of,
    .state_size = sizeof(State),
    .reset = reset,
    .set_tolerance = set_tolerance,
    .enter_initialization = enter_initialization,
    .exit_initialization = exit_initialization,
    .get_float64 = get_float64,
    .set_float64 = set_float64,
    .get_int = get_int,
    .set_int = set_int,
    .get_bool = get_bool,
    .set_bool = set_bool,
    .get_states = get_states,
    .set_states = set_states,
    .get_derivatives = get_derivatives,
    .get_event_indicators = get_event_indicators,
    .event_update = event_update,
    .completed_integrator_step = completed_integrator_step,
    .do_step = do_step,
    .terminated = terminated,
    .check_state = check_state,
    .state_restored = state_restored,
    .format = &FORMAT,
    .fields = fields,
    .after_read = after_read,
    .directional_derivative = directional_derivative,
};

/* Work counters of a Co-Simulation instance's integrator, for the benchmarks (bench/): not an
 * FMI function and not exported from the FMU (hidden visibility). component: what the FMI 2.0 or
 * 3.0 layer's instantiate returned (its first member is the FM_Instance). 0 on success. */
int sp_glue_cs_stats(void *component, SP_IntStats *s);
int sp_glue_cs_stats(void *component, SP_IntStats *s) {
    const FM_Instance *I = (const FM_Instance *)component;
    const Plant *S = I ? (const Plant *)I->m : NULL;
    if (!S || !S->integ || !s) return 1;
    sp_integrator_stats(S->integ, s);
    return 0;
}
