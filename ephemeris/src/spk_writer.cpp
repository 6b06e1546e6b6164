#include "aga/ephemeris/spk_writer.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "aga/ephemeris/errors.hpp"

namespace aga::ephemeris {

namespace {

constexpr std::size_t words_per_record = 128;    // DAF record: 1024 bytes = 128 doubles
constexpr int nd = 2, ni = 6;                    // SPK descriptor
constexpr int summary_size = nd + (ni + 1) / 2;  // 5 doubles
constexpr int summaries_per_record = 25;         // (128 - 3) / 5

template <typename T>
void put(std::vector<unsigned char>& buf, std::size_t off, T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    if (std::endian::native == std::endian::big)
        for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(buf.data() + off, b, sizeof(T));
}

void put_text(std::vector<unsigned char>& buf, std::size_t off, const std::string& s, std::size_t width) {
    for (std::size_t i = 0; i < width; ++i)
        buf[off + i] = static_cast<unsigned char>(i < s.size() ? s[i] : ' ');
}

}  // namespace

void write_spk(std::ostream& out, const std::vector<SpkSegmentSpec>& segments,
               const std::string& internal_name, const std::string& comments) {
    if (segments.empty()) throw InvalidInputError("SPK writer: no segments to write");
    std::vector<RawSpkSegment> raw;
    for (const auto& s : segments) {
        if (s.type != 13 && s.type != 9 && s.type != 12 && s.type != 8)
            throw InvalidInputError("SPK writer: type " + std::to_string(s.type) +
                                    " not supported (8, 9, 12, 13)");
        const bool hermite = s.type == 13 || s.type == 12;
        const bool equal = s.type == 8 || s.type == 12;
        if (s.degree < 1 || s.degree > 27 || (hermite && s.degree % 2 == 0))
            throw InvalidInputError("SPK writer: degree " + std::to_string(s.degree) + " invalid for type " +
                                    std::to_string(s.type) +
                                    " (Hermite 12/13: odd 1..27; Lagrange 8/9: 1..27)");
        const std::size_t window =
            hermite ? static_cast<std::size_t>((s.degree + 1) / 2) : static_cast<std::size_t>(s.degree + 1);
        const std::size_t n = s.samples.size();
        if (n < window || n < 2)
            throw InvalidInputError("SPK writer: segment '" + s.name + "' has " + std::to_string(n) +
                                    " states, fewer than its interpolation window of " +
                                    std::to_string(window));
        if (s.name.size() > 40) throw InvalidInputError("SPK writer: segment name longer than 40 characters");
        std::vector<double> d;
        d.reserve(7 * n + n / 100 + 2);
        for (std::size_t i = 0; i < n; ++i) {
            const auto& x = s.samples[i];
            if (!std::isfinite(x.et_tdb_s) || !x.position_m.allFinite() || !x.velocity_mps.allFinite())
                throw InvalidInputError("SPK writer: non-finite sample " + std::to_string(i));
            if (i > 0 && !(x.et_tdb_s > s.samples[i - 1].et_tdb_s))
                throw InvalidInputError("SPK writer: epochs not strictly increasing at sample " +
                                        std::to_string(i));
            for (int k = 0; k < 3; ++k) d.push_back(x.position_m[k] / 1000.0);  // SPK units: km, km/s
            for (int k = 0; k < 3; ++k) d.push_back(x.velocity_mps[k] / 1000.0);
        }
        if (equal) {
            // SPK RR types 8/12: start epoch, step, then the window/degree word and N.
            const double t0 = s.samples.front().et_tdb_s;
            const double step = (s.samples.back().et_tdb_s - t0) / static_cast<double>(n - 1);
            for (std::size_t i = 0; i < n; ++i)
                if (std::abs(s.samples[i].et_tdb_s - (t0 + step * static_cast<double>(i))) > 1e-6 * step)
                    throw InvalidInputError("SPK writer: type " + std::to_string(s.type) +
                                            " needs equally spaced epochs; sample " + std::to_string(i) +
                                            " is off");
            d.push_back(t0);
            d.push_back(step);
        } else {
            for (const auto& x : s.samples) d.push_back(x.et_tdb_s);
            // SPK RR types 9/13: directory of every 100th epoch, (N-1)/100 entries.
            for (std::size_t k = 1; k <= (n - 1) / 100; ++k) d.push_back(s.samples[k * 100 - 1].et_tdb_s);
        }
        // Lagrange types store the degree, Hermite types the window size minus one.
        d.push_back(static_cast<double>(hermite ? window - 1 : static_cast<std::size_t>(s.degree)));
        d.push_back(static_cast<double>(n));
        raw.push_back(RawSpkSegment{s.target, s.center, s.frame, s.type, s.samples.front().et_tdb_s,
                                    s.samples.back().et_tdb_s, s.name, std::move(d)});
    }
    write_spk_raw(out, raw, internal_name, comments);
}

void write_spk_raw(std::ostream& out, const std::vector<RawSpkSegment>& segments,
                   const std::string& internal_name, const std::string& comments) {
    if (segments.empty()) throw InvalidInputError("SPK writer: no segments to write");
    for (const auto& s : segments) {
        if (s.data.empty()) throw InvalidInputError("SPK writer: segment '" + s.name + "' has no data");
        if (s.name.size() > 40) throw InvalidInputError("SPK writer: segment name longer than 40 characters");
        if (!(s.start_tdb_s <= s.stop_tdb_s))
            throw InvalidInputError("SPK writer: segment '" + s.name + "' start after stop");
    }

    // Records: 1 file record, comment records, data, then summary/name record pairs.
    const std::size_t comment_records = comments.empty() ? 0 : (comments.size() + 1 + 999) / 1000;
    std::size_t next_word = (1 + comment_records) * words_per_record + 1;  // first data address (1-based)
    std::vector<std::pair<std::int64_t, std::int64_t>> addresses;
    for (const auto& seg : segments) {
        const auto& d = seg.data;
        addresses.emplace_back(static_cast<std::int64_t>(next_word),
                               static_cast<std::int64_t>(next_word + d.size() - 1));
        next_word += d.size();
    }
    const std::size_t data_records = (next_word - 1 + words_per_record - 1) / words_per_record;
    const std::size_t n_summary_records = (segments.size() + summaries_per_record - 1) / summaries_per_record;
    const std::size_t first_summary = data_records + 1;
    const std::size_t total_records = data_records + 2 * n_summary_records;
    std::vector<unsigned char> buf(total_records * 1024, 0);

    // File record (DAF RR, "The File Record").
    put_text(buf, 0, "DAF/SPK", 8);
    put<std::int32_t>(buf, 8, nd);
    put<std::int32_t>(buf, 12, ni);
    put_text(buf, 16, internal_name.substr(0, 60), 60);
    put<std::int32_t>(buf, 76, static_cast<std::int32_t>(first_summary));
    put<std::int32_t>(buf, 80, static_cast<std::int32_t>(first_summary + 2 * (n_summary_records - 1)));
    put<std::int32_t>(buf, 84, static_cast<std::int32_t>(total_records * words_per_record + 1));
    std::memcpy(buf.data() + 88, "LTL-IEEE", 8);
    static const char ftp[] = "FTPSTR:\r:\n:\r\n:\r\0:\x81:\x10\xce:ENDFTP";
    std::memcpy(buf.data() + 699, ftp, 28);

    // Comment area: NUL ends a line, EOT ends the text, 1000 characters per record.
    if (comment_records) {
        std::string c = comments;
        for (char& ch : c)
            if (ch == '\n') ch = '\0';
        c.push_back('\x04');
        for (std::size_t i = 0; i < c.size(); ++i)
            buf[1024 * (1 + i / 1000) + i % 1000] = static_cast<unsigned char>(c[i]);
    }

    for (std::size_t k = 0; k < segments.size(); ++k)
        for (std::size_t i = 0; i < segments[k].data.size(); ++i)
            put<double>(buf,
                        static_cast<std::size_t>(addresses[k].first - 1 + static_cast<std::int64_t>(i)) * 8,
                        segments[k].data[i]);

    for (std::size_t r = 0; r < n_summary_records; ++r) {
        const std::size_t rec = first_summary + 2 * r;  // 1-based record number
        const std::size_t base = (rec - 1) * 1024;
        const std::size_t first = r * summaries_per_record;
        const std::size_t count = std::min<std::size_t>(summaries_per_record, segments.size() - first);
        put<double>(buf, base, r + 1 < n_summary_records ? static_cast<double>(rec + 2) : 0.0);
        put<double>(buf, base + 8, r > 0 ? static_cast<double>(rec - 2) : 0.0);
        put<double>(buf, base + 16, static_cast<double>(count));
        for (std::size_t i = 0; i < count; ++i) {
            const RawSpkSegment& s = segments[first + i];
            const std::size_t off = base + 24 + i * summary_size * 8;
            put<double>(buf, off, s.start_tdb_s);
            put<double>(buf, off + 8, s.stop_tdb_s);
            const std::int32_t ints[6] = {s.target,
                                          s.center,
                                          s.frame,
                                          s.type,
                                          static_cast<std::int32_t>(addresses[first + i].first),
                                          static_cast<std::int32_t>(addresses[first + i].second)};
            for (int k = 0; k < 6; ++k) put<std::int32_t>(buf, off + 16 + 4 * k, ints[k]);
            put_text(buf, base + 1024 + i * summary_size * 8, s.name, summary_size * 8);
        }
        for (std::size_t i = count * summary_size * 8; i < 1024; ++i) buf[base + 1024 + i] = ' ';
    }

    out.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
    if (!out) throw EphemerisError("SPK writer: write failed");
}

namespace {

// The file versions: the checks first (so a bad segment list leaves no file behind), then the
// stream writer into the opened file.
template <typename Segments, typename Write>
void write_file(const std::string& path, const Segments& segments, Write write) {
    if (segments.empty()) throw InvalidInputError("SPK writer: no segments to write to '" + path + "'");
    std::ostringstream buf;
    write(buf);
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) throw EphemerisError("SPK writer: cannot create '" + path + "'");
    const std::string bytes = std::move(buf).str();
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw EphemerisError("SPK writer: write to '" + path + "' failed");
}

}  // namespace

void write_spk(const std::string& path, const std::vector<SpkSegmentSpec>& segments,
               const std::string& internal_name, const std::string& comments) {
    write_file(path, segments, [&](std::ostream& o) { write_spk(o, segments, internal_name, comments); });
}

void write_spk_raw(const std::string& path, const std::vector<RawSpkSegment>& segments,
                   const std::string& internal_name, const std::string& comments) {
    write_file(path, segments, [&](std::ostream& o) { write_spk_raw(o, segments, internal_name, comments); });
}

}  // namespace aga::ephemeris
