/*
 * What every block of the C cores shares: status codes, messages spelled as Python spells them,
 * parameter tables, and the vehicle parameters with their validation (auv_core/params.py).
 *
 * The cores are the numerics of auv_core in portable C99, operation for operation, with no FMI inside;
 * fmus/c_core/README.md states the API convention every block follows.
 */
#ifndef AUV_C_CORE_PARAMS_H
#define AUV_C_CORE_PARAMS_H

#include <stddef.h>

/* ------------------------------------------------------------------------------ status, messages */

/* What a core function returns; every code but AUV_OK comes with a message (the Python exception's text). */
typedef enum {
    AUV_OK = 0,
    AUV_PARAMETER_ERROR = 1,   /* auv_core.params.ParameterError: "parameter <name> = <repr> <reason>" */
    AUV_NONFINITE_STATE = 2,   /* auv_core.plant.NonFiniteStateError */
    AUV_SINGULAR_ATTITUDE = 3, /* auv_core.kinematics.SingularAttitudeError */
    AUV_NONFINITE_INPUT = 4,   /* auv_core.control.common.NonFiniteInputError */
    AUV_DOMAIN_ERROR = 5,      /* ValueError("math domain error") of Python's math module (sin(inf), ...) */
    AUV_NO_SAMPLE = 6          /* RuntimeError: commit() without a sample */
} AuvStatus;

/* A buffer this long holds every message in full (longer ones are truncated, never overrun). */
#define AUV_MESSAGE_SIZE 512

/* x as Python's repr(x) writes it: the shortest text that reads back as x ("0.1", "1e-05", "1e+16", "nan"). */
void auv_format_repr(double x, char *buf, size_t size);

/* x as Python's format(x, ".<precision>g") writes it (C's "%.<precision>g", but "nan" never signed). */
void auv_format_g(double x, int precision, char *buf, size_t size);

/* ------------------------------------------------------------------------------ parameter tables */

/*
 * Each block lists its parameters once, in FMU declaration order, as an X-macro: X(kind, name, rule).
 * The list declares the block's parameter struct (AUV_FIELD) and its table (AuvParameter), so every field
 * is named exactly as its FMU variable. kind is the FMI type; rule is the check of
 * auv_core.control.common.ParameterSpec (ANY: finite; NONZERO; NONNEGATIVE; POSITIVE; BOOL: none;
 * MODEL: finite, then the vehicle-model rules of auv_core.params.VehicleParams.validate).
 */
#define AUV_CTYPE_REAL double
#define AUV_CTYPE_INTEGER int
#define AUV_CTYPE_BOOLEAN int          /* fmi2Boolean: 0 false, anything else true */
#define AUV_CTYPE_STRING const char *  /* borrowed, NUL-terminated; read by init, not kept */
#define AUV_FIELD(kind, name, rule) AUV_CTYPE_##kind name;

typedef enum { AUV_REAL, AUV_INTEGER, AUV_BOOLEAN, AUV_STRING } AuvKind;
typedef enum {
    AUV_RULE_ANY,
    AUV_RULE_NONZERO,
    AUV_RULE_NONNEGATIVE,
    AUV_RULE_POSITIVE,
    AUV_RULE_BOOL,
    AUV_RULE_MODEL
} AuvRule;

typedef struct {
    const char *name; /* the FMU variable name = the struct field name */
    AuvKind kind;
    AuvRule rule;
    size_t offset; /* offsetof(<block>Params, name) */
} AuvParameter;

typedef struct {
    const char *block;              /* "plant", "reference", "dlismc", "pid", "dlpid", "vehicle" */
    size_t size;                    /* sizeof the parameter struct */
    size_t count;                   /* number of parameters */
    const AuvParameter *parameters; /* count entries, FMU declaration order */
} AuvParameterTable;

/* The table's entry named `name`, or NULL. */
const AuvParameter *auv_parameter_find(const AuvParameterTable *table, const char *name);

/*
 * auv_core.control.common.validate_parameters for the Reals of a parameter struct: in table order, the
 * first Real that is not finite or breaks its rule. Returns AUV_OK or AUV_PARAMETER_ERROR with the message.
 */
int auv_check_parameter_rules(const AuvParameterTable *table, const void *params, char *message, size_t size);

/* ------------------------------------------------------------------------------ vehicle parameters */

/* The vehicle parameters of docs/MODEL.md section 6 (auv_core.params.VehicleParams, in its field order). */
#define AUV_VEHICLE_PARAMETERS(X)                                                                          \
    X(REAL, m0, MODEL) X(REAL, Ixx, MODEL) X(REAL, Iyy, MODEL) X(REAL, Izz, MODEL) X(REAL, zG, MODEL)   \
    X(REAL, dt1, MODEL) X(REAL, dt2, MODEL) X(REAL, d1, MODEL) X(REAL, d2, MODEL)                        \
    X(REAL, K_T, MODEL) X(REAL, K_Q, MODEL) X(REAL, D_p, MODEL) X(REAL, sigma, MODEL)                    \
    X(REAL, rho, MODEL) X(REAL, g, MODEL) X(REAL, tau_max, MODEL)                                        \
    X(INTEGER, c_cor, MODEL) X(STRING, reaction_torque_mode, MODEL)

typedef struct {
    AUV_VEHICLE_PARAMETERS(AUV_FIELD)
} AuvVehicleParams;

extern const AuvParameterTable auv_vehicle_parameter_table;

/* Reaction-torque models of docs/MODEL.md section 3 (auv_core.params.REACTION_TORQUE_MODES). */
typedef enum { AUV_REACTION_PROPELLER = 0, AUV_REACTION_PAPER = 1, AUV_REACTION_OFF = 2 } AuvReactionTorqueMode;

/* The mode called `name` ("propeller", "paper", "off"); returns 0 if there is none of that name. */
int auv_reaction_torque_mode_from_name(const char *name, AuvReactionTorqueMode *mode);

/*
 * The thruster: its limit and the reaction-torque model (auv_core/reaction_torque.py), what
 * auv_core.plant.clip and auv_core.control.common.limit_thrust read. Derived once from the parameters.
 */
typedef struct {
    double tau_max;          /* thruster limit of every DOF (N or N m) */
    double torque_ratio;     /* K_Q / K_T (paper Eq. 8) */
    double propeller_factor; /* -sigma * torque_ratio * D_p, as Python multiplies it left to right */
    AuvReactionTorqueMode mode;
} AuvThruster;

/*
 * The rigid body of paper Eq. 10 (docs/MODEL.md section 2) with the constants auv_core/dynamics.py computes
 * from the parameters at every call, computed here once (the same operations, so the same doubles).
 */
typedef struct {
    double m0, Ixx, Iyy, Izz, zG, dt1, dt2, d1, d2, g;
    double c_cor;                                    /* the Coriolis factor 1 or 2 as a double */
    double mzg;                                      /* m0 * zG: M15 = M51, -M24 = -M42 */
    double wzg;                                      /* m0 * zG * g: restoring moment scale */
    double Izz_minus_Iyy, Ixx_minus_Izz, Iyy_minus_Ixx; /* the inertia differences of n(nu, eta) */
    double det_uq, det_vp;                           /* m0 Iyy - mzg^2, m0 Ixx - mzg^2: M's 2x2 blocks */
    AuvThruster thruster;
} AuvVehicle;

/*
 * auv_core.params.VehicleParams.validate: the first non-physical parameter, in Python's order. Returns
 * AUV_OK or AUV_PARAMETER_ERROR with e.g. "parameter m0 = -1.0 must be > 0".
 */
int auv_vehicle_check(const AuvVehicleParams *p, char *message, size_t size);

/* Check p, then derive the vehicle; on error *vehicle is left unchanged. */
int auv_vehicle_init(AuvVehicle *vehicle, const AuvVehicleParams *p, char *message, size_t size);

/*
 * The checks VehicleParams.validate makes on the thruster's parameters alone, in its order (what the PID
 * controllers carry: auv_core.control.pid.REACTION_MODEL; their other model parameters are the valid
 * stand-in's in Python, so no other check can fail there). Then derive the thruster.
 */
int auv_thruster_init(AuvThruster *thruster, double tau_max, double K_T, double K_Q, double D_p, double sigma,
                      const char *reaction_torque_mode, char *message, size_t size);

#endif
