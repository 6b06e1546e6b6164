#include "aga/server/trajectory_codec.hpp"

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace aga::server {

namespace {

// Layout before compression (little-endian, as on every machine agad targets):
//   "AGAT" u32 version=1 u32 ncols {u32 len, bytes}*ncols u64 nrows f64[nrows*ncols]
// and the blob is u64 raw_size followed by the zlib stream.
constexpr char k_magic[4] = {'A', 'G', 'A', 'T'};

template <class T>
void put(std::string& out, T v) {
    out.append(reinterpret_cast<const char*>(&v), sizeof v);
}

template <class T>
T get(const std::string& in, std::size_t& pos) {
    if (pos + sizeof(T) > in.size()) throw std::runtime_error("trajectory blob truncated");
    T v;
    std::memcpy(&v, in.data() + pos, sizeof v);
    pos += sizeof v;
    return v;
}

}  // namespace

std::string encode_trajectory(const aga::api::TrajectoryTable& table) {
    std::string raw(k_magic, 4);
    put<std::uint32_t>(raw, 1);
    put<std::uint32_t>(raw, static_cast<std::uint32_t>(table.columns.size()));
    for (const auto& c : table.columns) {
        put<std::uint32_t>(raw, static_cast<std::uint32_t>(c.size()));
        raw += c;
    }
    put<std::uint64_t>(raw, table.rows.size());
    for (const auto& row : table.rows)
        for (std::size_t i = 0; i < table.columns.size(); ++i)
            put<double>(raw, i < row.size() ? row[i] : std::numeric_limits<double>::quiet_NaN());

    uLongf bound = compressBound(static_cast<uLong>(raw.size()));
    std::string blob;
    put<std::uint64_t>(blob, raw.size());
    const std::size_t header = blob.size();
    blob.resize(header + bound);
    if (compress2(reinterpret_cast<Bytef*>(blob.data() + header), &bound,
                  reinterpret_cast<const Bytef*>(raw.data()), static_cast<uLong>(raw.size()),
                  Z_DEFAULT_COMPRESSION) != Z_OK)
        throw std::runtime_error("zlib compress2 failed");
    blob.resize(header + bound);
    return blob;
}

aga::api::TrajectoryTable decode_trajectory(const std::string& blob) {
    std::size_t pos = 0;
    const auto raw_size = get<std::uint64_t>(blob, pos);
    if (raw_size > (std::uint64_t{1} << 34)) throw std::runtime_error("trajectory blob size implausible");
    std::string raw(static_cast<std::size_t>(raw_size), '\0');
    uLongf len = static_cast<uLongf>(raw_size);
    if (uncompress(reinterpret_cast<Bytef*>(raw.data()), &len,
                   reinterpret_cast<const Bytef*>(blob.data() + pos),
                   static_cast<uLong>(blob.size() - pos)) != Z_OK ||
        len != raw_size)
        throw std::runtime_error("trajectory blob does not decompress");
    pos = 0;
    if (raw.size() < 4 || std::memcmp(raw.data(), k_magic, 4) != 0)
        throw std::runtime_error("trajectory blob magic");
    pos = 4;
    if (get<std::uint32_t>(raw, pos) != 1) throw std::runtime_error("trajectory blob version");
    aga::api::TrajectoryTable t;
    const auto ncols = get<std::uint32_t>(raw, pos);
    for (std::uint32_t i = 0; i < ncols; ++i) {
        const auto n = get<std::uint32_t>(raw, pos);
        if (pos + n > raw.size()) throw std::runtime_error("trajectory blob truncated");
        t.columns.emplace_back(raw.data() + pos, n);
        pos += n;
    }
    const auto nrows = get<std::uint64_t>(raw, pos);
    if (ncols && nrows > (raw.size() - pos) / (8 * ncols))
        throw std::runtime_error("trajectory blob truncated");
    t.rows.reserve(static_cast<std::size_t>(nrows));
    for (std::uint64_t r = 0; r < nrows; ++r) {
        std::vector<double> row(ncols);
        for (auto& v : row) v = get<double>(raw, pos);
        t.rows.push_back(std::move(row));
    }
    return t;
}

void decimate(aga::api::TrajectoryTable& table, std::size_t max_points) {
    const std::size_t n = table.rows.size();
    if (n <= max_points || max_points == 0) return;
    if (max_points == 1) {
        table.rows.resize(1);
        return;
    }
    std::vector<std::vector<double>> kept;
    kept.reserve(max_points);
    for (std::size_t k = 0; k < max_points; ++k) {
        const std::size_t i = k * (n - 1) / (max_points - 1);
        kept.push_back(std::move(table.rows[i]));
    }
    table.rows = std::move(kept);
}

}  // namespace aga::server
