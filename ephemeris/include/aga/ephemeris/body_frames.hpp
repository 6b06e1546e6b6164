#pragma once
// Body constants and body-fixed frames after NAIF's "PCK Required Reading": radii, GM, and the
// IAU rotation model
//   RA  = RA0  + RA1 T + RA2 T^2 + sum_i RA_i  sin(theta_i)
//   DEC = DEC0 + DEC1 T + DEC2 T^2 + sum_i DEC_i cos(theta_i)
//   W   = W0   + W1 d + W2 d^2   + sum_i W_i   sin(theta_i)
// (T Julian centuries and d days of TDB past J2000, theta_i the nutation-precession angles of
// the body's system barycentre), giving J2000 -> IAU_<body> = [W]_3 [90 - DEC]_1 [90 + RA]_3.
#include <Eigen/Dense>
#include <optional>
#include <string>
#include <vector>

namespace aga::ephemeris {

class KernelPool;

struct RotationModel {
    int body = 0;
    double ra[3] = {0, 0, 0};                     ///< deg, deg/century, deg/century^2
    double dec[3] = {0, 0, 0};                    ///< deg, deg/century, deg/century^2
    double pm[3] = {0, 0, 0};                     ///< deg, deg/day, deg/day^2
    std::vector<double> nut_ra, nut_dec, nut_pm;  ///< deg, one per angle
    std::vector<std::vector<double>> angles;      ///< theta_i polynomial in T: deg, deg/century, ...

    /// From BODYnnn_POLE_RA/_POLE_DEC/_PM (+ NUT_PREC_* and BODYbc_NUT_PREC_ANGLES); nullopt if absent.
    static std::optional<RotationModel> from_pool(const KernelPool& pool, int body);

    /// Right ascension and declination of the pole, prime meridian angle (rad) and their rates (rad/s).
    void angles_at(double et, double& ra_rad, double& dec_rad, double& w_rad, double& dra, double& ddec,
                   double& dw) const;
};

/// J2000 -> body-fixed rotation and its time derivative (for v_bf = R v + dR r).
struct FrameTransform {
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    Eigen::Matrix3d rate = Eigen::Matrix3d::Zero();
};

/// IAU_<body> at `et` (TDB s past J2000).
FrameTransform body_fixed_transform(const RotationModel& model, double et);

/// The planetocentric inertial frame of docs/api.md ("Conventions"): Z along the spin axis and X
/// toward the prime meridian, both frozen at `epoch_tdb_s`. Returns the rotation J2000 -> that frame.
Eigen::Matrix3d body_equator_inertial_rotation(const RotationModel& model, double epoch_tdb_s);

/// Spin axis unit vector (J2000) and sidereal rotation rate (rad/s, dW/dt) at `et`.
Eigen::Vector3d spin_axis_j2000(const RotationModel& model, double et);
double rotation_rate_rad_s(const RotationModel& model, double et);

struct BodyConstants {
    int id = 0;
    std::optional<Eigen::Vector3d> radii_m;  ///< a, b, c
    std::optional<double> gm_m3_s2;
    std::optional<RotationModel> rotation;
};

/// Constants of `body` from the pool (SI units).
BodyConstants body_constants_from_pool(const KernelPool& pool, int body);

/// Pool holding the built-in IAU 2009 constants (pck00010 values) and DE431 GMs.
const KernelPool& builtin_constants_pool();

}  // namespace aga::ephemeris
