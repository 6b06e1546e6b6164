#pragma once
// One bracketing root finder for the simulator's event locations (the altitude crossings of the
// stop conditions, Section 6.2, and the periapsis r . v = 0 inside a free step): regula falsi with
// the Illinois modification (Dowell & Jarratt, "A modified regula falsi method for computing the
// root of an equation", BIT 11 (1971) 168-174): when the same end of the bracket is kept twice in a
// row, its function value is halved, so that neither end stays fixed and the convergence is
// superlinear (order about 1.44) where plain regula falsi is only linear on a convex function.
//
// A header template: the function is called inline (the simulator's re-step from the start of a
// step), with no std::function in the loop.

#include <algorithm>
#include <cmath>
#include <utility>

namespace aga {

// Where the search stops: once the bracket is no wider than max(width_abs, width_rel |b|), once
// |f(b)| <= value (value = 0: only at an exact zero), or after max_iterations evaluations.
struct RootTolerance {
    double width_abs = 0.0;
    double width_rel = 0.0;
    double value = 0.0;
    int max_iterations = 60;
};

// One end of a bracket: the abscissa, the function's value there, and what the function computed
// on the way (for the simulator the integrated state), so the root's point needs no new evaluation.
template <class Payload>
struct RootPoint {
    double x = 0.0;
    double f = 0.0;
    Payload at{};
};

// The bracket when the search stopped. `b` is the end on the side of the initial `b` (the far side
// of the event: f(b) keeps the sign it started with, or is zero), `a` the near side, and `last` the
// last point evaluated (the latest secant estimate, on either side; the initial b when none was).
// An event that must be past its crossing takes b (a stop condition); one that only needs the
// closest estimate takes last (the periapsis' least altitude). The ends' `f` may have been halved
// by the Illinois step (only their signs are the function's); `last.f` is the function's value.
template <class Payload>
struct RootBracket {
    RootPoint<Payload> a, b, last;
    int evaluations = 0;
};

// Illinois regula falsi on [a.x, b.x] (a.x < b.x) where f(a) and f(b) have opposite signs (or f(b)
// is zero). `f(x, payload)` returns the function's value at x and may fill `payload`.
template <class Payload, class F>
RootBracket<Payload> illinois(F&& f, RootPoint<Payload> a, RootPoint<Payload> b, const RootTolerance& tol) {
    int side = 0;  // which end the last evaluation replaced: -1 b, +1 a
    int it = 0;
    RootPoint<Payload> last = b;
    for (; it < tol.max_iterations &&
           std::abs(b.x - a.x) > std::max(tol.width_abs, tol.width_rel * std::abs(b.x)) &&
           std::abs(b.f) > tol.value;
         ++it) {
        double c = (a.x * b.f - b.x * a.f) / (b.f - a.f);
        if (!(c > a.x && c < b.x)) c = 0.5 * (a.x + b.x);  // rounding put the secant outside
        Payload pc{};
        const double fc = f(c, pc);
        last = {c, fc, std::move(pc)};
        if ((fc < 0.0) == (b.f < 0.0)) {
            b = last;
            if (side == -1) a.f *= 0.5;
            side = -1;
        } else {
            a = last;
            if (side == 1) b.f *= 0.5;
            side = 1;
        }
    }
    return {std::move(a), std::move(b), std::move(last), it};
}

}  // namespace aga
