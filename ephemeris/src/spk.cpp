#include "aga/ephemeris/spk.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "aga/ephemeris/errors.hpp"

namespace aga::ephemeris {

namespace {

// Scratch buffer for one record; thread_local so concurrent look-ups need no lock and the hot
// path allocates nothing after the first call.
std::vector<double>& scratch(std::size_t n) {
    thread_local std::vector<double> buffer;
    if (buffer.size() < n) buffer.resize(n);
    return buffer;
}

constexpr int type1_record_size = 71;  // SPK RR type 1: 71 doubles per difference line
constexpr int max_window = 64;
constexpr int max_difference_dim = 50;  // type 21 MAXDIM bound (SPICE uses at most 25)

// Converts a count or index stored as a double; NaN, fractions beyond rounding, or values past
// 2^53 are corruption (and casting them would be undefined behaviour).
bool to_count(double v, std::int64_t& out) {
    if (!std::isfinite(v) || std::abs(v) > 9.0e15) return false;
    out = static_cast<std::int64_t>(std::llround(v));
    return std::abs(v - static_cast<double>(out)) < 1e-6;
}

// floor(x) clamped to [lo, hi] without an out-of-range cast.
std::int64_t clamped_floor(double x, std::int64_t lo, std::int64_t hi) {
    if (!(x >= static_cast<double>(lo))) return lo;  // also NaN
    if (x >= static_cast<double>(hi)) return hi;
    return std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(x)), lo, hi);
}

std::string fmt_double(double v) {
    std::ostringstream os;
    os.precision(17);
    os << v;
    return os.str();
}

}  // namespace

bool spk_type_supported(int type) {
    return type == 1 || type == 2 || type == 3 || type == 8 || type == 9 || type == 12 || type == 13 ||
           type == 21;
}

double lagrange_value(const double* t, const double* y, int n, double x) {
    // Neville's scheme: stable and needs no division by products of differences.
    double p[max_window];
    for (int i = 0; i < n; ++i) p[i] = y[i];
    for (int k = 1; k < n; ++k)
        for (int i = 0; i < n - k; ++i)
            p[i] = ((x - t[i + k]) * p[i] + (t[i] - x) * p[i + 1]) / (t[i] - t[i + k]);
    return p[0];
}

void hermite_value(const double* t, const double* y, const double* dy, int n, double x, double& value,
                   double& derivative) {
    // Newton divided differences on the doubled nodes z = t0,t0,t1,t1,...; the first difference
    // at a repeated node is the derivative (osculating interpolation).
    const int m = 2 * n;
    double z[2 * max_window] = {}, c[2 * max_window] = {};
    for (int k = 0; k < m; ++k) {
        z[k] = t[k / 2];
        c[k] = y[k / 2];
    }
    for (int j = 1; j < m; ++j)
        for (int k = m - 1; k >= j; --k)
            c[k] = (j == 1 && (k % 2) == 1) ? dy[k / 2] : (c[k] - c[k - 1]) / (z[k] - z[k - j]);
    double p = c[m - 1], dp = 0.0;
    for (int k = m - 2; k >= 0; --k) {
        dp = dp * (x - z[k]) + p;
        p = p * (x - z[k]) + c[k];
    }
    value = p;
    derivative = dp;
}

SpkFile::SpkFile(const std::string& path)
    : m_daf(std::make_unique<DafFile>(path)), m_file_name(std::filesystem::path(path).filename().string()) {
    if (m_daf->nd() != 2 || m_daf->ni() != 6)
        throw KernelFormatError("SPK file '" + path + "': ND=" + std::to_string(m_daf->nd()) +
                                ", NI=" + std::to_string(m_daf->ni()) + " (an SPK has ND=2, NI=6)");
    if (m_daf->id_word() != "DAF/SPK" && m_daf->id_word() != "NAIF/DAF")
        throw KernelFormatError("file '" + path + "' is a " + m_daf->id_word() + " file, not an SPK");
    const std::int64_t max_word = static_cast<std::int64_t>(m_daf->size_bytes() / 8);
    for (const DafArray& a : m_daf->arrays()) {
        SpkSegmentInfo s;
        s.start_tdb_s = a.doubles[0];
        s.stop_tdb_s = a.doubles[1];
        s.target = a.integers[0];
        s.center = a.integers[1];
        s.frame = a.integers[2];
        s.type = a.integers[3];
        s.begin = a.integers[4];
        s.end = a.integers[5];
        s.name = a.name;
        if (s.begin < 1 || s.end < s.begin || s.end > max_word)
            fail(s, "data addresses " + std::to_string(s.begin) + ".." + std::to_string(s.end) +
                        " outside the file (truncated?), which holds " + std::to_string(max_word) + " words");
        Layout l;
        const std::int64_t len = s.end - s.begin + 1;
        switch (s.type) {
            case 2:
            case 3: {
                // SPK RR types 2/3: records then INIT, INTLEN, RSIZE, N.
                if (len < 4) fail(s, "too short for a Chebyshev segment");
                double d[4];
                m_daf->read_doubles(s.end - 3, 4, d);
                l.init = d[0];
                l.intlen = d[1];
                const int per = s.type == 2 ? 3 : 6;
                if (!to_count(d[2], l.rsize) || !to_count(d[3], l.n) || !std::isfinite(l.init) ||
                    !(l.intlen > 0) || l.rsize < 2 + per || (l.rsize - 2) % per != 0 || l.n < 1 ||
                    l.rsize * l.n + 4 != len)
                    fail(s, "inconsistent Chebyshev directory (RSIZE=" + std::to_string(l.rsize) +
                                ", N=" + std::to_string(l.n) + ", length " + std::to_string(len) + ")");
                break;
            }
            case 1: {
                // SPK RR type 1: N records of 71, N final epochs, N/100 directory epochs, N.
                if (!to_count(m_daf->read_double(s.end), l.n) || l.n < 1 ||
                    l.n * (type1_record_size + 1) + l.n / 100 + 1 != len)
                    fail(s, "inconsistent type 1 layout (N=" + std::to_string(l.n) + ", length " +
                                std::to_string(len) + ")");
                l.window = 15;  // MAXDIM of type 1
                l.rsize = type1_record_size;
                break;
            }
            case 21: {
                // SPK RR type 21 (extended difference lines): N records of 4*MAXDIM+11, N final
                // epochs, N/100 directory epochs, MAXDIM, N.
                if (len < 2) fail(s, "too short");
                double d[2];
                m_daf->read_doubles(s.end - 1, 2, d);
                std::int64_t maxdim = 0;
                const bool counts_ok = to_count(d[0], maxdim) && to_count(d[1], l.n);
                l.window = maxdim;
                l.rsize = 4 * maxdim + 11;
                if (!counts_ok || maxdim < 1 || maxdim > max_difference_dim || l.n < 1 ||
                    l.n * (l.rsize + 1) + l.n / 100 + 2 != len)
                    fail(s, "inconsistent type 21 layout (MAXDIM=" + std::to_string(maxdim) +
                                ", N=" + std::to_string(l.n) + ", length " + std::to_string(len) + ")");
                break;
            }
            case 8:
            case 12: {
                // SPK RR types 8/12: N states of 6, then start epoch, step, window-1 (8: degree), N.
                if (len < 4) fail(s, "too short");
                double d[4];
                m_daf->read_doubles(s.end - 3, 4, d);
                l.init = d[0];
                l.step = d[1];
                std::int64_t stored = -1;
                // Type 8 stores the degree (window = degree+1); type 12 stores window-1 where the
                // Hermite degree is 2*window-1.
                const bool counts_ok = to_count(d[3], l.n) && to_count(d[2], stored);
                l.window = stored + 1;
                if (!counts_ok || !std::isfinite(l.init) || !(l.step > 0) || !std::isfinite(l.step) ||
                    l.n < 1 || 6 * l.n + 4 != len || l.window < 1 || l.window > max_window)
                    fail(s, "inconsistent equal-step layout (N=" + std::to_string(l.n) + ", window " +
                                std::to_string(l.window) + ", length " + std::to_string(len) + ")");
                break;
            }
            case 9:
            case 13: {
                // SPK RR types 9/13: N states, N epochs, (N-1)/100 directory epochs, window-1 (9: degree), N.
                if (len < 2) fail(s, "too short");
                double d[2];
                m_daf->read_doubles(s.end - 1, 2, d);
                std::int64_t stored = -1;
                const bool counts_ok = to_count(d[0], stored) && to_count(d[1], l.n);
                l.window = stored + 1;
                if (!counts_ok || l.n < 1 ||
                    (7 * l.n + (l.n - 1) / 100 + 2 != len && 7 * l.n + l.n / 100 + 2 != len) ||
                    l.window < 1 || l.window > max_window)
                    fail(s, "inconsistent unequal-step layout (N=" + std::to_string(l.n) + ", window " +
                                std::to_string(l.window) + ", length " + std::to_string(len) + ")");
                break;
            }
            default:
                break;  // unsupported types are listed but refused at evaluation
        }
        m_segments.push_back(s);
        m_layouts.push_back(l);
    }
}

void SpkFile::fail(const SpkSegmentInfo& s, const std::string& what) const {
    throw KernelFormatError("SPK file '" + path() + "', segment '" + s.name + "' (target " +
                            std::to_string(s.target) + ", centre " + std::to_string(s.center) + ", type " +
                            std::to_string(s.type) + "): " + what);
}

std::array<double, 6> SpkFile::evaluate(std::size_t index, double et) const {
    const SpkSegmentInfo& s = m_segments.at(index);
    if (!(et >= s.start_tdb_s && et <= s.stop_tdb_s))
        throw CoverageError("SPK file '" + path() + "': body " + std::to_string(s.target) + " at TDB " +
                            fmt_double(et) + " s is outside segment coverage " + fmt_double(s.start_tdb_s) +
                            " .. " + fmt_double(s.stop_tdb_s));
    const Layout& l = m_layouts[index];
    std::array<double, 6> out{};
    switch (s.type) {
        case 2:
        case 3:
            out = eval_chebyshev(s, l, et);
            break;
        case 1:
        case 21:
            out = eval_type1(s, l, et);
            break;
        case 8:
        case 9:
        case 12:
        case 13:
            out = eval_discrete(s, l, et);
            break;
        default:
            fail(s, "SPK data type " + std::to_string(s.type) +
                        " is not supported (supported: 1, 2, 3, 8, 9, 12, 13, 21)");
    }
    // Corrupt data (NaN, Inf or absurd coefficients) would give null states and a job that
    // "succeeded" with null results. No body of an SPK is 1e12 km (6,700 AU) from its centre or
    // moves faster than light (3e5 km/s); anything beyond that is refused by name.
    for (int i = 0; i < 6; ++i) {
        const double bound = i < 3 ? 1e12 : 3e5;
        if (!std::isfinite(out[static_cast<std::size_t>(i)]) ||
            std::abs(out[static_cast<std::size_t>(i)]) > bound)
            fail(s, std::string("corrupt data: the ") + (i < 3 ? "position" : "velocity") + " at TDB " +
                        fmt_double(et) + " s is " + fmt_double(out[static_cast<std::size_t>(i)]) +
                        (i < 3 ? " km" : " km/s") + " (not finite or beyond " +
                        (i < 3 ? "1e12 km)" : "the speed of light)"));
    }
    return out;
}

std::array<double, 6> SpkFile::eval_chebyshev(const SpkSegmentInfo& s, const Layout& l, double et) const {
    // SPK RR "Type 2: Chebyshev (position only)" / "Type 3: Chebyshev (position and velocity)".
    // the final epoch belongs to the last record
    const std::int64_t rec = clamped_floor((et - l.init) / l.intlen, 0, l.n - 1);
    std::vector<double>& buf = scratch(static_cast<std::size_t>(l.rsize));
    m_daf->read_doubles(s.begin + rec * l.rsize, static_cast<std::size_t>(l.rsize), buf.data());
    const double mid = buf[0], radius = buf[1];
    if (!(radius > 0)) fail(s, "record " + std::to_string(rec) + " has a non-positive radius");
    const int per = s.type == 2 ? 3 : 6;
    const int ncoef = static_cast<int>((l.rsize - 2) / per);
    const double x = (et - mid) / radius;
    if (std::abs(x) > 1.0 + 1e-9) fail(s, "record " + std::to_string(rec) + " does not cover the epoch");
    // Chebyshev polynomials T_k(x) and their derivatives by the three-term recurrence.
    double t[64 + 2], dt[64 + 2];
    std::vector<double> tv, dtv;
    double* T = t;
    double* dT = dt;
    if (ncoef > 64) {
        tv.resize(ncoef);
        dtv.resize(ncoef);
        T = tv.data();
        dT = dtv.data();
    }
    T[0] = 1.0;
    dT[0] = 0.0;
    if (ncoef > 1) {
        T[1] = x;
        dT[1] = 1.0;
    }
    for (int k = 2; k < ncoef; ++k) {
        T[k] = 2.0 * x * T[k - 1] - T[k - 2];
        dT[k] = 2.0 * T[k - 1] + 2.0 * x * dT[k - 1] - dT[k - 2];
    }
    std::array<double, 6> out{};
    for (int c = 0; c < 3; ++c) {
        const double* cf = buf.data() + 2 + c * ncoef;
        double p = 0.0, v = 0.0;
        for (int k = ncoef - 1; k >= 0; --k) {
            p += cf[k] * T[k];
            v += cf[k] * dT[k];
        }
        out[c] = p;
        if (s.type == 2) out[c + 3] = v / radius;
    }
    if (s.type == 3) {
        for (int c = 0; c < 3; ++c) {
            const double* cf = buf.data() + 2 + (c + 3) * ncoef;
            double v = 0.0;
            for (int k = ncoef - 1; k >= 0; --k) v += cf[k] * T[k];
            out[c + 3] = v;
        }
    }
    return out;
}

std::int64_t SpkFile::locate_epoch(std::int64_t epochs_addr, std::int64_t n, double et) const {
    // Index of the first epoch >= et (binary search directly on the mapped epoch table; the
    // directory of every 100th epoch is an optimisation for sequential-file access we don't need).
    std::int64_t lo = 0, hi = n - 1;
    if (m_daf->read_double(epochs_addr + hi) < et) return n;  // beyond the last epoch
    while (lo < hi) {
        const std::int64_t mid = lo + (hi - lo) / 2;
        if (m_daf->read_double(epochs_addr + mid) >= et)
            hi = mid;
        else
            lo = mid + 1;
    }
    return lo;
}

std::array<double, 6> SpkFile::eval_type1(const SpkSegmentInfo& s, const Layout& l, double et) const {
    // SPK RR "Type 1: Modified Difference Arrays" and "Type 21: Extended Modified Difference
    // Arrays" (type 1 is type 21 with MAXDIM = 15). Record selection: the first record whose final
    // epoch is >= et. Evaluation follows the algorithm of SPKE01/SPKE21: a variable-order
    // Adams-type difference line with reference epoch TL, step-size function G(MAXDIM), reference
    // position and velocity (interleaved), modified divided differences DT(MAXDIM,3), maximum
    // integration order + 1 KQMAX1 and per-component orders KQ(3).
    const int maxdim = static_cast<int>(l.window);
    const std::int64_t rsize = l.rsize;
    std::int64_t rec = locate_epoch(s.begin + l.n * rsize, l.n, et);
    if (rec >= l.n) rec = l.n - 1;
    std::vector<double>& buf = scratch(static_cast<std::size_t>(rsize));
    const double* r = buf.data();
    m_daf->read_doubles(s.begin + rec * rsize, static_cast<std::size_t>(rsize), buf.data());
    const double tl = r[0];
    const double* g = r + 1;  // G(1..MAXDIM)
    const double* ref = r + 1 + maxdim;
    const double refpos[3] = {ref[0], ref[2], ref[4]};
    const double refvel[3] = {ref[1], ref[3], ref[5]};
    const double* dt = ref + 6;  // DT(MAXDIM,3), column-major
    const double* orders = dt + 3 * maxdim;
    std::int64_t counts[4] = {0, 0, 0, 0};
    bool counts_ok = true;
    for (int k = 0; k < 4; ++k) counts_ok = to_count(orders[k], counts[k]) && counts_ok;
    const int kqmax1 = counts_ok ? static_cast<int>(std::clamp<std::int64_t>(counts[0], -1, 999)) : -1;
    int kq[3];
    for (int k = 0; k < 3; ++k) kq[k] = static_cast<int>(std::clamp<std::int64_t>(counts[k + 1], -1, 999));
    if (!counts_ok || kqmax1 < 2 || kqmax1 > maxdim + 1 || kq[0] < 0 || kq[0] > maxdim || kq[1] < 0 ||
        kq[1] > maxdim || kq[2] < 0 || kq[2] > maxdim)
        fail(s,
             "corrupt difference line " + std::to_string(rec) + " (KQMAX1=" + std::to_string(kqmax1) + ")");

    const double delta = et - tl;
    double tp = delta;
    const int mq2 = kqmax1 - 2;
    double fc[max_difference_dim + 2] = {}, wc[max_difference_dim + 2] = {}, w[max_difference_dim + 4] = {};
    for (int j = 1; j <= mq2; ++j) {
        if (g[j - 1] == 0.0) fail(s, "zero step size in difference line " + std::to_string(rec));
        fc[j] = tp / g[j - 1];
        wc[j] = delta / g[j - 1];
        tp = delta + g[j - 1];
    }
    for (int j = 1; j <= kqmax1; ++j) w[j] = 1.0 / static_cast<double>(j);
    // Integrate the difference table twice (position) and once (velocity): the recurrence keeps
    // JX + KS = KQMAX1, so W is indexed within 1..KQMAX1.
    int ks = kqmax1 - 1;
    int ks1 = ks - 1;
    int jx = 0;
    while (ks >= 2) {
        ++jx;
        for (int j = 1; j <= jx; ++j) w[j + ks] = fc[j] * w[j + ks1] - wc[j] * w[j + ks];
        ks = ks1;
        --ks1;
    }
    std::array<double, 6> out{};
    for (int i = 0; i < 3; ++i) {
        double sum = 0.0;
        for (int j = kq[i]; j >= 1; --j) sum += dt[i * maxdim + (j - 1)] * w[j + ks];
        out[i] = refpos[i] + delta * (refvel[i] + delta * sum);
    }
    for (int j = 1; j <= jx; ++j) w[j + ks] = fc[j] * w[j + ks1] - wc[j] * w[j + ks];
    --ks;
    for (int i = 0; i < 3; ++i) {
        double sum = 0.0;
        for (int j = kq[i]; j >= 1; --j) sum += dt[i * maxdim + (j - 1)] * w[j + ks];
        out[i + 3] = refvel[i] + delta * sum;
    }
    return out;
}

std::array<double, 6> SpkFile::eval_discrete(const SpkSegmentInfo& s, const Layout& l, double et) const {
    // SPK RR types 8/9 (Lagrange) and 12/13 (Hermite). Window selection as the spec describes:
    // an even window puts et between its two middle states; an odd window centres on the state
    // nearest et; near the ends the window slides so it stays inside the segment.
    const bool equal = (s.type == 8 || s.type == 12);
    const std::int64_t n = l.n;
    const std::int64_t w = std::min<std::int64_t>(l.window, n);
    const std::int64_t epochs_addr = s.begin + 6 * n;
    auto epoch = [&](std::int64_t i) {
        return equal ? l.init + static_cast<double>(i) * l.step : m_daf->read_double(epochs_addr + i);
    };
    std::int64_t left;  // index with epoch(left) <= et < epoch(left+1)
    if (n == 1) {
        left = 0;
    } else if (equal) {
        left = clamped_floor((et - l.init) / l.step, 0, n - 2);
    } else {
        std::int64_t first_ge = locate_epoch(epochs_addr, n, et);
        left = (first_ge < n && m_daf->read_double(epochs_addr + first_ge) == et) ? first_ge : first_ge - 1;
        left = std::clamp<std::int64_t>(left, 0, n - 2);
    }
    std::int64_t first;
    if (w % 2 == 0) {
        first = left - w / 2 + 1;
    } else {
        std::int64_t nearest = left;
        if (n > 1 && std::abs(epoch(left + 1) - et) < std::abs(et - epoch(left))) nearest = left + 1;
        first = nearest - (w - 1) / 2;
    }
    first = std::clamp<std::int64_t>(first, 0, n - w);
    const int m = static_cast<int>(w);
    double t[max_window];
    std::vector<double>& states = scratch(static_cast<std::size_t>(6 * m));
    m_daf->read_doubles(s.begin + 6 * first, static_cast<std::size_t>(6 * m), states.data());
    for (int i = 0; i < m; ++i) t[i] = epoch(first + i);
    for (int i = 1; i < m; ++i)
        if (!(t[i] > t[i - 1]))
            fail(s, "epochs not strictly increasing near index " + std::to_string(first + i));
    std::array<double, 6> out{};
    double y[max_window], dy[max_window];
    const bool hermite = (s.type == 12 || s.type == 13);
    for (int c = 0; c < 3; ++c) {
        for (int i = 0; i < m; ++i) {
            y[i] = states[6 * i + c];
            dy[i] = states[6 * i + c + 3];
        }
        if (hermite) {
            hermite_value(t, y, dy, m, et, out[c], out[c + 3]);
        } else {
            out[c] = lagrange_value(t, y, m, et);
            out[c + 3] = lagrange_value(t, dy, m, et);  // type 8/9 interpolate velocity separately
        }
    }
    return out;
}

}  // namespace aga::ephemeris
