/*
 * Kinematics of the 6-DOF vehicle (kinematics.h): auv_core/kinematics.py operation for operation.
 * eta = (x, y, z, phi, theta, psi) in the inertial NED frame, nu = (u, v, w, p, q, r) in the body frame.
 */
#include "kinematics.h"

#include <math.h>
#include <stdio.h>

#include "internal.h"
#include "params.h"

void auv_attitude(double phi, double theta, double psi, AuvAttitude *a) {
    a->cf = cos(phi);
    a->sf = sin(phi);
    a->ct = cos(theta);
    a->st = sin(theta);
    a->cp = cos(psi);
    a->sp = sin(psi);
}

void auv_rotation_matrix(double phi, double theta, double psi, double R[9]) {
    AuvAttitude a;
    auv_attitude(phi, theta, psi, &a);
    const double cf = a.cf, sf = a.sf, ct = a.ct, st = a.st, cp = a.cp, sp = a.sp;
    R[0] = cp * ct;
    R[1] = -sp * cf + cp * st * sf;
    R[2] = sp * sf + cp * cf * st;
    R[3] = sp * ct;
    R[4] = cp * cf + sp * st * sf;
    R[5] = -cp * sf + sp * st * cf;
    R[6] = -st;
    R[7] = ct * sf;
    R[8] = ct * cf;
}

void auv_attitude_transform(double phi, double theta, double T[9]) {
    const double cf = cos(phi), sf = sin(phi), ct = cos(theta), tt = tan(theta);
    T[0] = 1.0;
    T[1] = sf * tt;
    T[2] = cf * tt;
    T[3] = 0.0;
    T[4] = cf;
    T[5] = -sf;
    T[6] = 0.0;
    T[7] = sf / ct;
    T[8] = cf / ct;
}

void auv_eta_dot_at(const AuvAttitude *a, const double nu[6], double eta_dot[6]) {
    const double cf = a->cf, sf = a->sf, ct = a->ct, st = a->st, cp = a->cp, sp = a->sp;
    const double u = nu[0], v = nu[1], w = nu[2], p = nu[3], q = nu[4], r = nu[5];
    const double qr = q * sf + r * cf; /* Python evaluates it twice; the same double */
    eta_dot[0] = u * cp * ct + v * (-sp * cf + cp * st * sf) + w * (sp * sf + cp * cf * st);
    eta_dot[1] = u * sp * ct + v * (cp * cf + sp * st * sf) + w * (-cp * sf + sp * st * cf);
    eta_dot[2] = -u * st + v * ct * sf + w * ct * cf;
    eta_dot[3] = p + qr * st / ct;
    eta_dot[4] = q * cf - r * sf;
    eta_dot[5] = qr / ct;
}

void auv_eta_dot(const double eta[6], const double nu[6], double eta_dot[6]) {
    AuvAttitude a;
    auv_attitude(eta[3], eta[4], eta[5], &a);
    auv_eta_dot_at(&a, nu, eta_dot);
}

void auv_body_velocity_at(const AuvAttitude *a, const double eta_rate[6], double nu[6]) {
    const double cf = a->cf, sf = a->sf, ct = a->ct, st = a->st, cp = a->cp, sp = a->sp;
    const double xd = eta_rate[0], yd = eta_rate[1], zd = eta_rate[2];
    const double phid = eta_rate[3], thetad = eta_rate[4], psid = eta_rate[5];
    nu[0] = cp * ct * xd + sp * ct * yd - st * zd;
    nu[1] = (-sp * cf + cp * st * sf) * xd + (cp * cf + sp * st * sf) * yd + ct * sf * zd;
    nu[2] = (sp * sf + cp * cf * st) * xd + (-cp * sf + sp * st * cf) * yd + ct * cf * zd;
    nu[3] = phid - st * psid;
    nu[4] = cf * thetad + sf * ct * psid;
    nu[5] = -sf * thetad + cf * ct * psid;
}

void auv_body_velocity(const double eta[6], const double eta_rate[6], double nu[6]) {
    AuvAttitude a;
    auv_attitude(eta[3], eta[4], eta[5], &a);
    auv_body_velocity_at(&a, eta_rate, nu);
}

int auv_check_pitch(double theta, const double *time, char *message, size_t size) {
    if (!(fabs(cos(theta)) < AUV_COS_MARGIN)) return AUV_OK;
    char value[40], margin[40], when[64] = "";
    auv_format_g(theta, 6, value, sizeof value);
    auv_format_repr(AUV_PITCH_SINGULARITY_MARGIN, margin, sizeof margin); /* str(1e-3) = "0.001" */
    if (time != NULL) {
        char t[40];
        auv_format_g(*time, 6, t, sizeof t);
        snprintf(when, sizeof when, " at t = %s s", t);
    }
    return auv_fail(message, size, AUV_SINGULAR_ATTITUDE,
                    "theta = %s rad is within %s rad of +-pi/2%s: the Euler-angle transform T(eta) is "
                    "singular there (docs/MODEL.md section 1)",
                    value, margin, when);
}
