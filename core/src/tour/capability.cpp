#include "aga/tour/capability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "aga/conics.hpp"

namespace aga::tour {

namespace {

// The unpowered turn of a hyperbola of |V∞| = v with periapsis r: 2 asin(1 / (1 + r v² / mu)).
double grazing_turn(double v, double r, double mu) { return 2.0 * std::asin(1.0 / (1.0 + r * v * v / mu)); }

CapabilityPoint above_atmosphere(double v, double r, double mu) {
    CapabilityPoint p;
    p.ratio = 1.0;
    p.turn_rad = grazing_turn(v, r, mu);
    p.feasible = true;
    p.analytic = true;
    return p;
}

double distance(double v_in, double v_out, double turn, const CapabilitySample& c) {
    const double v = c.ratio * v_in;
    return std::sqrt(std::max(0.0, v_out * v_out + v * v - 2.0 * v_out * v * std::cos(turn - c.turn_rad)));
}

}  // namespace

std::vector<CapabilityPoint> capability_front(const std::vector<CapabilityPoint>& points, double v_inf_mps,
                                              double interface_radius_m, double mu) {
    std::vector<CapabilityPoint> cand{above_atmosphere(v_inf_mps, interface_radius_m, mu)};
    for (const auto& p : points)
        if (p.feasible && !p.analytic && p.ratio < 1.0 && std::isfinite(p.turn_rad) && p.ratio > 0.0)
            cand.push_back(p);
    // By decreasing ratio (the analytic point first), then increasing turn; keep a point only when it
    // turns more than every point of higher ratio.
    std::stable_sort(cand.begin() + 1, cand.end(), [](const CapabilityPoint& a, const CapabilityPoint& b) {
        return a.ratio != b.ratio ? a.ratio > b.ratio : a.turn_rad > b.turn_rad;
    });
    std::vector<CapabilityPoint> front{cand.front()};
    for (std::size_t k = 1; k < cand.size(); ++k)
        if (cand[k].turn_rad > front.back().turn_rad && cand[k].ratio < front.back().ratio)
            front.push_back(cand[k]);
    return front;
}

Capability build_capability(const CapabilityGrid& g) {
    if (g.v_inf_mps.size() < 2 || g.exit_theta_rad.empty() || !g.fly || !(g.mu_m3_s2 > 0.0) ||
        !(g.interface_radius_m > 0.0))
        throw std::invalid_argument("build_capability: at least two V-infinities, one exit angle and a pass");
    for (std::size_t i = 1; i < g.v_inf_mps.size(); ++i)
        if (!(g.v_inf_mps[i] > g.v_inf_mps[i - 1]))
            throw std::invalid_argument("build_capability: the V-infinities must increase");
    for (std::size_t j = 1; j < g.exit_theta_rad.size(); ++j)
        if (!(g.exit_theta_rad[j] > g.exit_theta_rad[j - 1]))
            throw std::invalid_argument("build_capability: the exit angles must increase");
    Capability c;
    c.interface_radius_m = g.interface_radius_m;
    c.mu_m3_s2 = g.mu_m3_s2;
    c.exit_theta_rad = g.exit_theta_rad;
    for (double v : g.v_inf_mps) {
        CapabilityRow row;
        row.v_inf_mps = v;
        for (double th : g.exit_theta_rad) {
            CapabilityPoint p = g.fly(v, th);
            p.exit_theta_rad = th;
            p.analytic = false;
            row.points.push_back(p);
        }
        row.front = capability_front(row.points, v, g.interface_radius_m, g.mu_m3_s2);
        c.rows.push_back(std::move(row));
    }
    return c;
}

bool capability_covers(const Capability& c, double v_in) {
    return !c.rows.empty() && v_in >= c.rows.front().v_inf_mps && v_in <= c.rows.back().v_inf_mps;
}

CapabilitySample capability_at(const Capability& c, double v_in, double exit_theta_rad) {
    if (!capability_covers(c, v_in))
        throw std::invalid_argument("capability_at: |V-infinity| outside the table");
    const auto& th = c.exit_theta_rad;
    CapabilitySample out;
    out.exit_theta_rad = exit_theta_rad;
    if (th.empty() || exit_theta_rad < th.front() || exit_theta_rad > th.back()) return out;  // not feasible
    std::size_t i = 0;
    while (i + 2 < c.rows.size() && v_in > c.rows[i + 1].v_inf_mps) ++i;
    std::size_t j = 0;
    while (j + 2 < th.size() && exit_theta_rad > th[j + 1]) ++j;
    const double wv = (v_in - c.rows[i].v_inf_mps) / (c.rows[i + 1].v_inf_mps - c.rows[i].v_inf_mps);
    const double wt =
        th.size() == 1 ? 0.0 : std::clamp((exit_theta_rad - th[j]) / (th[j + 1] - th[j]), 0.0, 1.0);
    const std::size_t j1 = th.size() == 1 ? j : j + 1;
    out.feasible = true;
    double ratio = 0.0, turn = 0.0, atm = 0.0, az = 0.0;
    const auto add = [&](std::size_t row, std::size_t col, double w) {
        if (w == 0.0) return;
        const CapabilityPoint& p = c.rows[row].points[col];
        out.feasible = out.feasible && p.feasible;
        ratio += w * p.ratio;
        turn += w * p.turn_rad;
        atm += w * p.atmospheric_turn_rad;
        az += w * p.azimuth_rad;
    };
    add(i, j, (1.0 - wv) * (1.0 - wt));
    add(i, j1, (1.0 - wv) * wt);
    add(i + 1, j, wv * (1.0 - wt));
    add(i + 1, j1, wv * wt);
    out.ratio = ratio;
    out.turn_rad = turn;
    out.atmospheric_turn_rad = atm;
    out.azimuth_rad = az;
    return out;
}

CapabilityChoice capability_choice(const Capability& c, const Vec3& v_inf_in, const Vec3& v_inf_out) {
    const double vi = v_inf_in.norm(), vo = v_inf_out.norm();
    const double turn = angle_between(v_inf_in, v_inf_out);
    CapabilityChoice best;
    // At ratio 1 every turn up to the grazing hyperbola's is flown above the atmosphere.
    const double graze = grazing_turn(vi, c.interface_radius_m, c.mu_m3_s2);
    best.sample.ratio = 1.0;
    best.sample.turn_rad = std::min(turn, graze);
    best.sample.feasible = true;
    best.sample.analytic = true;
    best.dv_mps = distance(vi, vo, turn, best.sample);
    best.covered = capability_covers(c, vi);
    if (!best.covered || c.exit_theta_rad.empty()) return best;
    const double t0 = c.exit_theta_rad.front(), t1 = c.exit_theta_rad.back();
    constexpr double infeasible = std::numeric_limits<double>::infinity();
    const auto f = [&](double th) {
        const CapabilitySample s = capability_at(c, vi, th);
        return s.feasible ? distance(vi, vo, turn, s) : infeasible;
    };
    constexpr int n = 64;
    const auto at = [&](int j) { return t0 + (t1 - t0) * static_cast<double>(j) / n; };
    int jb = -1;
    double fb = infeasible;
    for (int j = 0; j <= n; ++j) {
        const double v = f(at(j));
        if (v < fb) {
            fb = v;
            jb = j;
        }
    }
    if (jb < 0) return best;  // no feasible pass at this |V∞⁻|
    double th_best = at(jb);
    // Golden-section search on the two intervals about the best grid point (an infeasible
    // evaluation counts as infinitely far, so the search stays on the feasible side).
    double lo = at(std::max(0, jb - 1)), hi = at(std::min(n, jb + 1));
    const double g = 0.5 * (std::sqrt(5.0) - 1.0);
    double x1 = hi - g * (hi - lo), x2 = lo + g * (hi - lo), f1 = f(x1), f2 = f(x2);
    for (int k = 0; k < 40; ++k) {
        if (f1 < f2) {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1);
        } else {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2);
        }
    }
    if (std::min(f1, f2) < fb) {
        th_best = f1 < f2 ? x1 : x2;
        fb = std::min(f1, f2);
    }
    if (fb < best.dv_mps) {
        best.dv_mps = fb;
        best.sample = capability_at(c, vi, th_best);
    }
    return best;
}

}  // namespace aga::tour
