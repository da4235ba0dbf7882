/* Physics of the electro-pneumatic Stewart platform: plain C functions of plain structs, no FMI
 * types, so that it can be unit-tested on its own (tests/c/) and wrapped by any interface.
 * The equations are those of docs/model.md; equation numbers refer to the seed paper. */
#ifndef SP_PHYSICS_H
#define SP_PHYSICS_H

#include <stddef.h>

#if defined(__GNUC__)
#define SP_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define SP_PRINTF(a, b)
#endif

/* The chamber unit's state layout (chamber.h): SP_NPNEU pneumatic states first in each leg, 1 for
 * the default FMU (p_d), 2 for the two-chamber one (p_p, p_n); the include path picks the unit. */
#include "chamber_layout.h"

#define SP_NLEGS 6
#define SP_NPL (SP_NPNEU + 4) /* states per leg: the pneumatic ones, x_pos, x_pos_dot, d, d_dot */
#define SP_NSTATES (SP_NLEGS * SP_NPL) /* 30 (default), 36 (two-chamber) */
#define SP_NEVENTS 31 /* per leg: friction, lower end stop, upper end stop; then the domain; then per leg the
                        base and the platform joint's stop (docs/model.md 7.3) */
#define SP_EV_DOMAIN 18 /* index of the domain indicator z_dom */
#define SP_EV_JOINT0 19 /* index of leg 1's base-joint indicator: 19 + 2 i + (0: base, 1: platform) */

/* State index of quantity k (SP_K_*) of leg i (0-based), docs/model.md section 9. */
#define SP_IDX(i, k) (SP_NPL * (i) + (k))
enum { SP_K_X_POS = SP_NPNEU, SP_K_X_POS_DOT, SP_K_D, SP_K_D_DOT };
/* The names of a leg's states, in SP_IDX order (leg[i].<name>). */
extern const char *const SP_STATE_NAMES[SP_NPL];

/* Every field is a Real parameter of modelDescription.xml with the same name (c_B[1] -> c_B[0],
 * pose0.x .. pose0.gamma -> pose0[0..5]); the generated variable table refers to the fields by
 * offsetof and checks the count, so the two cannot drift. Start values live in the XML only. */
typedef struct {
    double r_A, r_B, theta_A, theta_B;          /* geometry, eqs. 2-8 */
    double m, I_xx, I_yy, I_zz, c_B[3], g;      /* platform */
    double A_pn, M_p, d_min, d_max, V_0p, V_0n; /* cylinder */
    double p_m, gamma1, R_g, T_s, k_v, u_max;   /* pneumatics, eqs. 53-54 */
    double b, F_c0, F_s0, v_s, v_eps;           /* friction, eqs. 48-52 */
    double k_rod, c_rod, k_stop, c_stop;        /* rod compliance, end stops */
    double theta_A_max, theta_B_max;            /* joint limits, eqs. 5, 9 */
    double pose0[6];                            /* initial pose x, y, z, alpha, beta, gamma */
    double p_s, p_atm, C_v, b_cr, r_lam, rho_0, T_0; /* valve, ISO 6358 (docs/model.md 8.1-8.2) */
    double k_joint, c_joint;                    /* joint stops' stiffness and damping (docs/model.md 6.1) */
} SP_Params;

/* Integer parameters of modelDescription.xml (checked like SP_Params). */
typedef struct {
    int frictionModel; /* SP_FRICTION_SMOOTH or SP_FRICTION_STICK_SLIP */
    int valveModel;    /* SP_VALVE_PAPER or SP_VALVE_PHYSICAL */
    int jointModel;    /* SP_JOINT_FREE or SP_JOINT_STOPS */
} SP_IntParams;
enum { SP_FRICTION_SMOOTH = 1, SP_FRICTION_STICK_SLIP = 2 };
enum { SP_VALVE_PAPER = 1, SP_VALVE_PHYSICAL = 2 };
enum { SP_JOINT_FREE = 1, SP_JOINT_STOPS = 2 };

/* Discrete state of the hybrid model (docs/model.md section 7). */
typedef struct {
    int slip[SP_NLEGS];  /* 0: stuck, +1: slipping forwards, -1: slipping backwards */
    int lower[SP_NLEGS]; /* in contact with the lower end stop (x_pos < 0) */
    int upper[SP_NLEGS]; /* in contact with the upper end stop (x_pos > stroke) */
    int joint_A[SP_NLEGS]; /* the base joint in contact with its stop (theta_A > theta_A_max; 6.1) */
    int joint_B[SP_NLEGS]; /* the platform joint in contact with its stop (theta_B > theta_B_max) */
} SP_Modes;

/* One mode change at an event, for the log. */
typedef enum {
    SP_EV_STICK, SP_EV_BREAKAWAY, SP_EV_REVERSAL,
    SP_EV_LOWER_ON, SP_EV_LOWER_OFF, SP_EV_UPPER_ON, SP_EV_UPPER_OFF,
    SP_EV_JOINT_A_ON, SP_EV_JOINT_A_OFF, SP_EV_JOINT_B_ON, SP_EV_JOINT_B_OFF
} SP_EventKind;
typedef struct {
    int leg;
    SP_EventKind kind;
    double F_app; /* applied force at the change [N]; a joint's change: its angle [rad] */
} SP_ModeChange;
#define SP_MAX_CHANGES 64

typedef struct {
    double u[SP_NLEGS]; /* valve command voltages [V] */
    double F_ext[3];    /* external force at the reference point, base frame [N] */
    double M_ext[3];    /* external moment about the reference point, base frame [N.m] */
} SP_Inputs;

typedef struct {
    double pose[6];  /* x, y, z [m], alpha, beta, gamma [rad] */
    double vel[3];   /* velocity of the reference point, base frame [m/s] */
    double omega[3]; /* angular velocity, base frame [rad/s] */
    double F[SP_NLEGS], p_p[SP_NLEGS], p_n[SP_NLEGS], theta_A[SP_NLEGS], theta_B[SP_NLEGS];
    double p_d[SP_NLEGS];  /* p_p - p_n (eq. 60): the default model's state, the two-chamber one's output */
    double F_fr[SP_NLEGS]; /* friction force on the piston, opposing positive x_pos_dot */
    double mdot_p[SP_NLEGS], mdot_n[SP_NLEGS]; /* valve mass flow into chamber p, n [kg/s] */
    double mdot_supply;    /* total mass flow drawn from the supply [kg/s] */
    double M_A[SP_NLEGS], M_B[SP_NLEGS]; /* the joint stops' moments tau_A, tau_B (6.1) [N.m] */
} SP_Outputs;

/* Joint positions from the parameters (eqs. 2-8). */
typedef struct {
    double a[SP_NLEGS][3]; /* base joints A_i, base frame */
    double b[SP_NLEGS][3]; /* platform joints B_i, platform frame */
    double cos_max[2];     /* cos(theta_A_max), cos(theta_B_max): the joint stops' indicators (6.1) */
} SP_Geometry;

/* Inverse kinematics of one pose (eqs. 10-15, 25). */
typedef struct {
    double R[3][3];
    double Rb[SP_NLEGS][3]; /* R b_i */
    double d[SP_NLEGS];     /* leg lengths */
    double s[SP_NLEGS][3];  /* unit leg vectors A_i -> B_i */
    double J[6][6];         /* rows [s_i^T, ((R b_i) x s_i)^T] */
} SP_Kin;

/* The joints' cosines c_A = s.n_A, c_B = s.n_B of a pose and their rates (docs/model.md 6.1): the
 * joint-stop indicators and the event handling need them, the contact law their angles. */
typedef struct {
    double c_A[SP_NLEGS], c_B[SP_NLEGS];
    double c_A_dot[SP_NLEGS], c_B_dot[SP_NLEGS]; /* valid if has_rates */
    int has_rates; /* an evaluation computes the rates only where a joint is in contact */
} SP_JointKin;

typedef enum {
    SP_OK = 0,
    SP_BAD_PARAM,   /* a parameter is non-physical */
    SP_UNREACHABLE, /* pose0 cannot be reached, or is not an equilibrium inside the stroke */
    SP_DOMAIN,      /* a state is outside the physical domain of the model */
    SP_FK_FAIL,     /* forward kinematics did not converge */
    SP_SINGULAR,    /* the Jacobian or the mass matrix is singular */
    SP_END          /* the trajectory reached the end of the model's domain: no smaller step cures it
                       (docs/model.md 11) */
} SP_Status;

/* Room for one diagnostic message. */
typedef struct {
    char text[512];
} SP_Msg;

/* The memo of forward kinematics' chord iterations (sp_fk_memo): the factorised leg Jacobian
 * J(q), T_w(q)^-1 and the leg lengths at the pose q. It is a pure function of q, rebuilt whenever
 * the warm start is another pose (bitwise), so no result depends on whether it was kept: FMU
 * states may carry it and serialization drops it (valid = 0). */
typedef struct {
    double q[6];
    double d[SP_NLEGS];
    double LU[6][6];
    double Tw_inv[3][3];
    int piv[6];
    int valid;
} SP_FKMemo;

/* Warm start of forward kinematics: the last converged pose (per instance, never global). */
typedef struct {
    double pose[6];
    int valid;
    int tight; /* converge to rounding, not just to SP_FK_TOL (for difference quotients) */
    SP_FKMemo memo;
} SP_FKCache;

/* Results of one evaluation of the model at a state. */
typedef struct {
    double dx[SP_NSTATES];
    SP_Outputs out;
    double x_pos_ddot[SP_NLEGS];
    double F_app[SP_NLEGS]; /* applied force on each piston at zero piston velocity (7.1) */
    double z[SP_NEVENTS];   /* event indicators (7.3) */
    SP_JointKin jk;         /* the joints' cosines and rates at the evaluation's pose and twist (6.1) */
    int fk_iterations;
} SP_Eval;

#define SP_FK_TOL 1e-12  /* m, on the leg lengths (docs/model.md section 4) */
#define SP_FK_MAXIT 50
#define SP_D_MARGIN 0.05 /* fraction of the stroke a leg may exceed [d_min, d_max] by */

SP_Status sp_check_params(const SP_Params *P, SP_Msg *msg);
void sp_geometry(const SP_Params *P, SP_Geometry *G);
void sp_rotation(double alpha, double beta, double gamma, double R[3][3]);
void sp_ik(const SP_Geometry *G, const double pose[6], SP_Kin *K);
/* tight: after reaching SP_FK_TOL, continue Newton while the residual still decreases (to
 * rounding), so that the pose is a smooth function of d and not of the warm start. */
SP_Status sp_fk(const SP_Geometry *G, const double d[SP_NLEGS], const double guess[6],
                double pose[6], SP_Kin *K, int *iterations, int tight, SP_Msg *msg);
/* sp_fk with chord iterations on the memo's factorised Jacobian at the warm start (built there
 * if the memo belongs to another pose; Newton takes over if the chord contracts too slowly).
 * Same convergence criteria as sp_fk; the result depends on d, guess and tight only. */
SP_Status sp_fk_memo(const SP_Geometry *G, const double d[SP_NLEGS], const double guess[6],
                     double pose[6], SP_Kin *K, int *iterations, int tight, SP_FKMemo *memo, SP_Msg *msg);
/* Stores J(q)'s factors (LU, piv from sp_lu6 of K->J with K = sp_ik at q) in the memo. */
void sp_fk_memo_set(SP_FKMemo *memo, const double q[6], const SP_Kin *K, const double LU[6][6], const int piv[6]);
void sp_joint_angles(const SP_Kin *K, double theta_A[SP_NLEGS], double theta_B[SP_NLEGS]);
double sp_friction_smooth(const SP_Params *P, double v);
double sp_end_stop(const SP_Params *P, int lower, int upper, double x_pos, double x_pos_dot);
double sp_applied_force(const SP_Params *P, const SP_Modes *M, int leg, const double x[SP_NSTATES]);
SP_Status sp_check_int_params(const SP_IntParams *IP, SP_Msg *msg);
/* Is M a discrete state of the hybrid model (piston modes -1, 0, +1; contact flags 0, 1)? 0 if
 * so, else -1 and msg names the first leg that fails. */
int sp_check_modes(const SP_Modes *M, SP_Msg *msg);
/* The state at rest at pose0 in static equilibrium (docs/model.md 10), with the joint stops'
 * wrench there when jointModel = stops and pose0 puts a joint beyond its limit. */
SP_Status sp_initial_state(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, const SP_Inputs *in,
                           double x[SP_NSTATES], SP_FKCache *cache, SP_Msg *msg);
/* Modes at the start: contact flags from the positions, pistons stuck where the force allows,
 * joints in contact where jk (x's joint kinematics, sp_joint_kin; NULL: jointModel = free) puts
 * them beyond their limits. */
void sp_initial_modes(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, double x[SP_NSTATES],
                      const SP_JointKin *jk, SP_Modes *M);
/* Event handling of docs/model.md 7.4: updates the modes (and x_pos_dot where a piston stops),
 * records the changes and sets *states_changed when x was modified. Returns the number of
 * changes. */
int sp_update_modes(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, double x[SP_NSTATES],
                    const SP_JointKin *jk, SP_Modes *M, SP_ModeChange changes[SP_MAX_CHANGES],
                    int *states_changed);
/* The joints' cosines and rates of the state x (docs/model.md 6.1): forward kinematics warm-started
 * from cache (which it updates, as sp_eval does: pass a copy to leave the caller's warm start as it
 * is) and the twist t = J^-1 d_dot. */
SP_Status sp_joint_kin(const SP_Params *P, const SP_Geometry *G, const double x[SP_NSTATES], SP_FKCache *cache,
                       SP_JointKin *jk, SP_Msg *msg);
/* The joints' cosines alone (no rates: what the indicators need) of the state x, forward
 * kinematics as sp_joint_kin's. */
SP_Status sp_joint_cosines(const SP_Params *P, const SP_Geometry *G, const double x[SP_NSTATES], SP_FKCache *cache,
                           SP_JointKin *jk, SP_Msg *msg);
/* The joint stops' wrench on the platform at its reference point, added to W (docs/model.md 6.1),
 * and their moments tau_A, tau_B (0 out of contact or with jointModel = free), for the kinematics
 * K of leg lengths d and the joints' kinematics jk. */
void sp_joint_stops(const SP_Params *P, const SP_IntParams *IP, const SP_Modes *M, const SP_Kin *K,
                    const double d[SP_NLEGS], const SP_JointKin *jk, double W[6], double M_A[SP_NLEGS],
                    double M_B[SP_NLEGS]);
/* Valve mass flows into chamber p and n for command u at chamber pressures p_p, p_n
 * (docs/model.md 8.1-8.2; valveModel 1: the paper's ideal source); *mdot_s: drawn from the supply. */
void sp_valve_flows(const SP_Params *P, const SP_IntParams *IP, double u, double p_p, double p_n,
                    double *mdot_p, double *mdot_n, double *mdot_s);
/* ISO 6358 orifice: mass flow from port 1 to port 2 at full opening (8.1), signed. */
double sp_orifice_flow(const SP_Params *P, double p_1, double p_2);
/* Domain indicator z_dom of the states (7.3): > 0 inside the model's domain. */
double sp_domain_indicator(const SP_Params *P, const double x[SP_NSTATES]);
/* Why z_dom reached 0 at x: leg, quantity and what the user can change (11). */
void sp_domain_reason(const SP_Params *P, const SP_IntParams *IP, const double x[SP_NSTATES], SP_Msg *msg);
/* z_dom at or below this ends the simulation (the state at a located root, to rounding). */
#define SP_DOMAIN_END_TOL 1e-6
/* Warnings about the operating envelope at the initial state x (8.4): returns 1 and a message if
 * p_m is not the mean of p_s and p_atm or a leg needs more than the valve can hold. */
int sp_envelope_warning(const SP_Params *P, const SP_IntParams *IP, const double x[SP_NSTATES],
                        SP_Msg *msg);
/* Event indicators (7.3) from the state, the modes and the joints' cosines jk (sp_joint_kin, or
 * an evaluation's ev->jk; NULL is allowed with jointModel = free only, else the joint indicators
 * are NaN): the values sp_eval writes into ev->z (root finding calls this, not sp_eval). */
void sp_indicators(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G, const SP_Modes *M,
                   const double x[SP_NSTATES], const SP_JointKin *jk, double z[SP_NEVENTS]);
/* SP_OK if every indicator is finite, else SP_DOMAIN with a message naming the first one. */
SP_Status sp_check_indicators(const double z[SP_NEVENTS], SP_Msg *msg);
SP_Status sp_eval(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                  const SP_Modes *M, const SP_Inputs *in, const double x[SP_NSTATES],
                  SP_FKCache *cache, SP_Eval *ev, SP_Msg *msg);
/* sp_eval for integrators: the same dx, F_app and outputs bit for bit, except the joint
 * angles ev->out.theta_A/theta_B and the event indicators ev->z, which are not computed (no
 * derivative depends on them: the joint angles' acos calls are ~7 % of an evaluation, and root
 * finding computes the indicators itself, sp_indicators). */
SP_Status sp_eval_rhs(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                      const SP_Modes *M, const SP_Inputs *in, const double x[SP_NSTATES],
                      SP_FKCache *cache, SP_Eval *ev, SP_Msg *msg);
/* What sp_eval adds to sp_eval_rhs at the same x and modes: the joint angles of ev's pose and
 * the event indicators (SP_DOMAIN if one is not finite); then ev is sp_eval's, bit for bit. */
SP_Status sp_eval_complete(const SP_Params *P, const SP_IntParams *IP, const SP_Geometry *G,
                          const SP_Modes *M, const double x[SP_NSTATES], SP_Eval *ev, SP_Msg *msg);
/* The fastest physical time scale of the model [s] (docs/model.md, "Work bound"): the shortest
 * of 1/omega of the stiffest oscillator (piston on rod, end stop and air springs; platform on
 * the rods) and of the damping times of the piston. Valid parameters (sp_check_params). */
double sp_fastest_time_scale(const SP_Params *P);
/* The same, and in *which (if not NULL) which of the time scales it is, with its formula. */
double sp_time_scale(const SP_Params *P, const char **which);
/* sp_check_params refuses a parameter set whose fastest time scale is below this [s]: 1e-7 s
 * (k_stop = 1e14 N/m) made an end-stop impact exhaust a 1 ms step's work budget, while sets at
 * 1e-6 s were carried (docs/model.md 12). */
#define SP_TAU_MIN 1e-6

#endif
