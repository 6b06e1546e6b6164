#include "aga/tour/tour.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>

#include "aga/conics.hpp"
#include "aga/constants.hpp"
#include "aga/patch/patch.hpp"
#include "aga/planning/islands.hpp"

namespace aga::tour {

namespace {
constexpr double day_s = constants::seconds_per_day;

// asin(a / (a + rp)), the half turn of a hyperbola with a = mu / v², and its derivative in rp.
double half_turn(double a, double rp) { return std::asin(a / (a + rp)); }
double half_turn_derivative(double a, double rp) { return -a / ((a + rp) * std::sqrt(rp * (rp + 2.0 * a))); }
}  // namespace

const char* model_name(FlybyModel m) {
    switch (m) {
        case FlybyModel::ga:
            return "ga";
        case FlybyModel::powered_ga:
            return "powered_ga";
        case FlybyModel::aga:
            return "aga";
    }
    return "?";
}

double periapsis_for_turn(double v_in, double v_out, double turn_rad, double mu) {
    if (!(v_in > 0.0) || !(v_out > 0.0) || !(mu > 0.0))
        throw std::invalid_argument("periapsis_for_turn: speeds and mu must be positive");
    if (!(turn_rad > 0.0)) return std::numeric_limits<double>::infinity();
    if (turn_rad >= constants::pi) return 0.0;
    const double a1 = mu / (v_in * v_in), a2 = mu / (v_out * v_out);
    const auto f = [&](double rp) { return half_turn(a1, rp) + half_turn(a2, rp) - turn_rad; };
    // A bracket [lo, hi] with f(lo) > 0 > f(hi): f decreases from pi - turn to -turn.
    const double am = std::sqrt(a1 * a2);
    double lo = 0.0, hi = am;
    while (f(hi) > 0.0) {
        lo = hi;
        hi *= 2.0;
        if (!std::isfinite(hi)) return std::numeric_limits<double>::infinity();
    }
    // Start from the unpowered hyperbola of the mean a: rp = a (1 / sin(turn / 2) - 1).
    double rp = std::clamp(am * (1.0 / std::sin(0.5 * turn_rad) - 1.0), lo, hi);
    if (!(rp > lo && rp < hi)) rp = 0.5 * (lo + hi);
    for (int i = 0; i < 200; ++i) {
        const double fr = f(rp);
        if (fr == 0.0) return rp;
        if (fr > 0.0)
            lo = rp;
        else
            hi = rp;
        double next = rp - fr / (half_turn_derivative(a1, rp) + half_turn_derivative(a2, rp));
        if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);  // Newton left the bracket: bisect
        if (std::abs(next - rp) <= 1e-14 * rp || hi - lo <= 1e-15 * hi) return next;
        rp = next;
    }
    return rp;
}

FlybyOutcome powered_flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s) {
    FlybyOutcome o;
    const double vi = v_inf_in.norm(), vo = v_inf_out.norm();
    o.turn_rad = angle_between(v_inf_in, v_inf_out);
    o.periapsis_radius_m = periapsis_for_turn(vi, vo, o.turn_rad, mu);
    if (std::isinf(o.periapsis_radius_m))
        o.dv_mps = std::abs(vo - vi);
    else
        o.dv_mps = std::abs(std::sqrt(vo * vo + 2.0 * mu / o.periapsis_radius_m) -
                            std::sqrt(vi * vi + 2.0 * mu / o.periapsis_radius_m));
    if (o.periapsis_radius_m < s.min_periapsis_radius_m) {
        o.penalty_mps = s.periapsis_penalty_per_s * (s.min_periapsis_radius_m - o.periapsis_radius_m);
        o.feasible = false;
    }
    return o;
}

FlybyOutcome unpowered_flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s) {
    FlybyOutcome o;
    const double vi = v_inf_in.norm(), vo = v_inf_out.norm();
    o.turn_rad = angle_between(v_inf_in, v_inf_out);
    const double a = mu / (vi * vi);
    const double max_turn = 2.0 * std::asin(a / (a + s.min_periapsis_radius_m));
    const double excess = std::max(0.0, o.turn_rad - max_turn);
    o.feasible = excess == 0.0;
    o.periapsis_radius_m = o.feasible ? (o.turn_rad > 0.0 ? a * (1.0 / std::sin(0.5 * o.turn_rad) - 1.0)
                                                          : std::numeric_limits<double>::infinity())
                                      : s.min_periapsis_radius_m;
    o.dv_mps = std::sqrt(std::max(0.0, vi * vi + vo * vo - 2.0 * vi * vo * std::cos(excess)));
    return o;
}

FlybyOutcome aga_flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s) {
    if (s.capability) {
        const CapabilityChoice c = capability_choice(*s.capability, v_inf_in, v_inf_out);
        FlybyOutcome o;
        o.turn_rad = angle_between(v_inf_in, v_inf_out);
        o.dv_mps = c.dv_mps;
        o.periapsis_radius_m = s.atmosphere_radius_m;
        o.atmospheric_turn_rad = c.sample.analytic ? 0.0 : c.sample.atmospheric_turn_rad;
        o.v_inf_ratio = c.sample.ratio;
        o.exit_theta_rad = c.sample.exit_theta_rad;
        o.azimuth_rad = c.sample.azimuth_rad;
        o.capability_turn_rad = c.sample.turn_rad;
        o.above_atmosphere = c.sample.analytic;
        o.capability_covered = c.covered;
        return o;
    }
    const double ra = s.atmosphere_radius_m;
    FlybySettings above = s;
    above.min_periapsis_radius_m = ra;
    FlybyOutcome o = powered_flyby(v_inf_in, v_inf_out, mu, above);
    if (o.periapsis_radius_m >= ra) return o;  // the turn needs no atmosphere
    const double vi = v_inf_in.norm(), vo = v_inf_out.norm();
    o.penalty_mps = 0.0;
    o.feasible = true;
    o.periapsis_radius_m = ra;
    o.atmospheric_turn_rad = o.turn_rad - half_turn(mu / (vi * vi), ra) - half_turn(mu / (vo * vo), ra);
    const double v_entry = std::sqrt(vi * vi + 2.0 * mu / ra);
    const double v_exit = v_entry * std::exp(-o.atmospheric_turn_rad / s.lift_to_drag);
    o.dv_mps = std::abs(std::sqrt(vo * vo + 2.0 * mu / ra) - v_exit);
    return o;
}

FlybyOutcome flyby(const Vec3& v_inf_in, const Vec3& v_inf_out, double mu, const FlybySettings& s) {
    switch (s.model) {
        case FlybyModel::ga:
            return unpowered_flyby(v_inf_in, v_inf_out, mu, s);
        case FlybyModel::powered_ga:
            return powered_flyby(v_inf_in, v_inf_out, mu, s);
        case FlybyModel::aga:
            return aga_flyby(v_inf_in, v_inf_out, mu, s);
    }
    throw std::logic_error("flyby: unknown model");
}

double insertion_dv(double v_inf, double mu, double rp, double e) {
    return std::abs(std::sqrt(v_inf * v_inf + 2.0 * mu / rp) - std::sqrt(mu * (1.0 + e) / rp));
}

std::pair<std::vector<double>, std::vector<double>> TourProblem::bounds() const {
    std::vector<double> lo{launch_window_days.first}, hi{launch_window_days.second};
    for (const auto& b : tof_days) {
        lo.push_back(b.first);
        hi.push_back(b.second);
    }
    return {lo, hi};
}

namespace {
// The Lambert arcs of the legs; false when one cannot be solved.
bool solve_legs(const TourProblem& p, const std::vector<double>& x, TourEvaluation& ev) {
    const std::size_t n = p.bodies.size();
    std::vector<State> st(n);
    double t = x[0];
    std::vector<double> epochs(n);
    for (std::size_t i = 0; i < n; ++i) {
        if (i > 0) t += x[i];
        epochs[i] = t * day_s;
        st[i] = p.state(i, epochs[i]);
    }
    ev.legs.resize(n - 1);
    for (std::size_t i = 0; i + 1 < n; ++i) {
        std::vector<patch::LambertSolution> sols;
        try {
            sols = patch::solve_lambert(st[i].head<3>(), st[i + 1].head<3>(), x[i + 1] * day_s, p.mu_sun);
        } catch (const std::invalid_argument&) {
            return false;
        }
        if (sols.empty() || !sols[0].v1_mps.allFinite() || !sols[0].v2_mps.allFinite()) return false;
        LegOutcome& l = ev.legs[i];
        l.departure_tdb_s = epochs[i];
        l.arrival_tdb_s = epochs[i + 1];
        l.departure_velocity_mps = sols[0].v1_mps;
        l.arrival_velocity_mps = sols[0].v2_mps;
        l.v_inf_departure_mps = sols[0].v1_mps - st[i].tail<3>();
        l.v_inf_arrival_mps = sols[0].v2_mps - st[i + 1].tail<3>();
    }
    return true;
}
}  // namespace

TourEvaluation evaluate(const TourProblem& p, const std::vector<double>& x) {
    const std::size_t n = p.bodies.size();
    if (n < 2 || x.size() != n || p.flybys.size() != n - 2)
        throw std::invalid_argument("tour: the decision vector, bodies and flybys do not agree");
    TourEvaluation ev;
    ev.objective = invalid_fitness;
    for (std::size_t i = 1; i < n; ++i) ev.time_of_flight_days += x[i];
    if (!solve_legs(p, x, ev)) return ev;
    ev.valid = true;
    for (std::size_t k = 0; k + 2 < n; ++k) {
        FlybyOutcome f = flyby(ev.legs[k].v_inf_arrival_mps, ev.legs[k + 1].v_inf_departure_mps,
                               p.bodies[k + 1].mu_m3_s2, p.flybys[k]);
        ev.flyby_dv_mps += f.dv_mps;
        ev.penalty_mps += f.penalty_mps;
        ev.flybys.push_back(f);
    }
    ev.launch_v_inf_mps = ev.legs.front().v_inf_departure_mps.norm();
    ev.launch_dv_mps = std::max(0.0, ev.launch_v_inf_mps - p.launch.v_inf_free_mps);
    if (p.launch.v_inf_max_mps)
        ev.constraint_violation += std::max(0.0, ev.launch_v_inf_mps - *p.launch.v_inf_max_mps);
    ev.arrival_v_inf_mps = ev.legs.back().v_inf_arrival_mps.norm();
    switch (p.arrival.kind) {
        case ArrivalSettings::Kind::v_inf:
            ev.arrival_dv_mps = ev.arrival_v_inf_mps;
            break;
        case ArrivalSettings::Kind::orbit:
            ev.arrival_dv_mps = insertion_dv(ev.arrival_v_inf_mps, p.bodies.back().mu_m3_s2,
                                             p.arrival.periapsis_radius_m, p.arrival.eccentricity);
            break;
        case ArrivalSettings::Kind::flyby:
            ev.arrival_dv_mps = 0.0;
            break;
    }
    if (p.arrival.v_inf_max_mps)
        ev.constraint_violation += std::max(0.0, ev.arrival_v_inf_mps - *p.arrival.v_inf_max_mps);
    if (p.max_duration_days)
        ev.constraint_violation += std::max(0.0, ev.time_of_flight_days - *p.max_duration_days);
    ev.total_dv_mps = ev.launch_dv_mps + ev.flyby_dv_mps + ev.arrival_dv_mps;
    ev.objective = ev.total_dv_mps + ev.penalty_mps + p.constraint_weight * ev.constraint_violation;
    if (!std::isfinite(ev.objective)) ev.objective = invalid_fitness;
    return ev;
}

namespace {
// Thrown by the fitness once the search is cancelled; caught by search().
struct StopSearch {};

// An island's lowest first objective: SADE's champion, or the best of a MOEA/D population.
double island_best(const planning::Island& i) {
    double best = std::numeric_limits<double>::infinity();
    if (!i.champion_f.empty()) return i.champion_f[0];
    for (const auto& f : i.f) best = std::min(best, f[0]);
    return best;
}

// The non-dominated points of every island's population (both objectives minimised; the invalid
// tours and exact duplicates left out), by increasing first objective.
std::vector<FrontPoint> front_of(const TourProblem& p, const std::vector<planning::Island>& islands) {
    std::vector<std::pair<std::vector<double>, std::vector<double>>> all;  // (f, x)
    for (const auto& i : islands)
        for (std::size_t k = 0; k < i.x.size(); ++k)
            if (i.f[k][0] < invalid_fitness) all.emplace_back(i.f[k], i.x[k]);
    std::sort(all.begin(), all.end());
    std::vector<FrontPoint> out;
    double best_time = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < all.size(); ++k) {
        if (k > 0 && all[k].first == all[k - 1].first) continue;
        // Sorted by (objective, time): a point is non-dominated when its time beats every earlier one's.
        if (!(all[k].first[1] < best_time)) continue;
        best_time = all[k].first[1];
        out.push_back({all[k].second, evaluate(p, all[k].second)});
    }
    return out;
}
}  // namespace

SearchResult search(const TourProblem& p, const SearchSettings& s) {
    if (s.seeds.empty()) throw std::invalid_argument("tour search: no seeds");
    const bool front = s.objectives == Objectives::total_dv_and_time;
    planning::Problem prob;
    auto b = p.bounds();
    prob.lo = b.first;
    prob.hi = b.second;
    prob.objectives = front ? 2 : 1;
    // Cancellation seen while a step runs (by `poll`): the next evaluation of every island throws, so
    // that the step ends at once; the search is then reported cancelled.
    auto stop = std::make_shared<std::atomic<bool>>(false);
    prob.fitness = [&p, front, stop](const std::vector<double>& x) {
        if (stop->load(std::memory_order_relaxed)) throw StopSearch{};
        const TourEvaluation ev = evaluate(p, x);
        if (front) return std::vector<double>{ev.objective, ev.time_of_flight_days};
        return std::vector<double>{ev.objective};
    };
    planning::IslandsSettings is;
    if (front) {
        planning::Moead moead;
        moead.generations = s.generations;
        moead.neighbourhood = std::min<std::size_t>(20, s.population - 1);
        is.algorithm = moead;
    } else {
        planning::Sade sade;
        sade.generations = s.generations;
        is.algorithm = sade;
    }
    is.population = s.population;
    is.seeds = s.seeds;
    is.steps = s.steps;
    is.threads = s.threads;
    is.cancelled = [&s, stop] { return stop->load() || (s.cancelled && s.cancelled()); };
    is.poll = [&s, stop] {
        if (s.cancelled && s.cancelled()) *stop = true;
        if (s.poll) s.poll();
    };
    if (s.after_step)
        is.after_step = [&s](std::size_t done, const std::vector<planning::Island>& islands) {
            double best = std::numeric_limits<double>::infinity();
            long evals = 0;
            for (const auto& i : islands) {
                best = std::min(best, island_best(i));
                evals += i.evaluations;
            }
            s.after_step(done, best, evals);
        };
    SearchResult out;
    planning::IslandsResult r;
    try {
        r = planning::run_islands(prob, is);
    } catch (const StopSearch&) {
        out.cancelled = true;
        return out;
    }
    out.steps_done = r.steps_done;
    out.cancelled = r.cancelled;
    double best = std::numeric_limits<double>::infinity();
    for (const auto& i : r.islands) {
        out.evaluations += i.evaluations;
        const double f = island_best(i);
        out.island_best.push_back(f);
        if (f < best) {
            best = f;
            out.seed = i.seed;
            if (!front) out.x = i.champion_x;
        }
    }
    if (front) {
        out.front = front_of(p, r.islands);
        if (!out.front.empty()) out.x = out.front.front().x;
    }
    if (!out.x.empty()) out.best = evaluate(p, out.x);
    return out;
}

}  // namespace aga::tour
