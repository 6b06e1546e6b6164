#include "aga/ephemeris/builtin.hpp"

#include <erfa.h>
#include <erfam.h>

#include <string>

#include "aga/ephemeris/errors.hpp"

namespace aga::ephemeris {

namespace {

constexpr double au_m = ERFA_DAU;  // IAU 2012 astronomical unit, m
constexpr double au_per_day_to_mps = ERFA_DAU / 86400.0;

void to_si(const double pv[2][3], Eigen::Vector3d& p, Eigen::Vector3d& v) {
    p = Eigen::Vector3d(pv[0][0], pv[0][1], pv[0][2]) * au_m;
    v = Eigen::Vector3d(pv[1][0], pv[1][1], pv[1][2]) * au_per_day_to_mps;
}

}  // namespace

bool builtin_knows(int body) {
    if (body == 0 || body == 10 || body == 301 || body == 399) return true;
    if (body >= 1 && body <= 8) return true;
    return body >= 199 && body <= 899 && body % 100 == 99;
}

void builtin_heliocentric_state(int body, double et, Eigen::Vector3d& p, Eigen::Vector3d& v) {
    if (!builtin_knows(body))
        throw UnknownBodyError("body " + std::to_string(body) +
                               " is not in the built-in ephemeris (it knows 0, 1-8, 10, 199-899, 301, 399)");
    const double d1 = 2451545.0, d2 = et / 86400.0;
    if (d2 < -365250.0 || d2 > 365250.0)  // eraPlan94 is valid 1000-3000 AD
        throw CoverageError("built-in ephemeris: body " + std::to_string(body) + " at TDB " +
                            std::to_string(et) +
                            " s is outside its coverage 1000-3000 AD (-3.156e10 .. 3.156e10 s)");
    if (body == 10) {
        p.setZero();
        v.setZero();
        return;
    }
    double pv[2][3];
    if (body == 0 || body == 399 || body == 301) {
        double pvh[2][3], pvb[2][3];
        eraEpv00(d1, d2, pvh, pvb);
        if (body == 0) {
            // SSB wrt Sun = Earth_helio - Earth_bary
            for (int i = 0; i < 2; ++i)
                for (int k = 0; k < 3; ++k) pv[i][k] = pvh[i][k] - pvb[i][k];
            to_si(pv, p, v);
            return;
        }
        to_si(pvh, p, v);
        if (body == 301) {
            double pm[2][3];
            eraMoon98(d1, d2, pm);
            Eigen::Vector3d pmoon, vmoon;
            to_si(pm, pmoon, vmoon);
            p += pmoon;
            v += vmoon;
        }
        return;
    }
    const int np = body < 10 ? body : body / 100;
    const int status = eraPlan94(d1, d2, np, pv);
    if (status < 0 || status == 1)
        throw CoverageError("built-in ephemeris (eraPlan94): body " + std::to_string(body) + " at TDB " +
                            std::to_string(et) + " s is outside 1000-3000 AD");
    to_si(pv, p, v);
}

}  // namespace aga::ephemeris
