#pragma once
// Reader of NAIF's Double precision Array File (DAF) architecture, after the "DAF Required
// Reading": a 1024-byte file record, an optional comment area, and a doubly linked list of
// summary records (each followed by its name record) describing arrays of doubles.
//
// The file is memory-mapped read-only, so a 100 MB kernel costs address space, not RAM; every
// access is bounds-checked against the file size and a violation throws KernelFormatError naming
// the file and the problem.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace aga::ephemeris {

/// Byte order of the doubles and integers of a binary kernel.
enum class ByteOrder { little_endian, big_endian };

/// One array of a DAF: its summary (ND doubles, NI integers) and its name.
struct DafArray {
    std::vector<double> doubles;
    std::vector<std::int32_t> integers;
    std::string name;
};

class DafFile {
public:
    /// Opens and maps `path`, reads the file record and every summary. Throws KernelFormatError.
    explicit DafFile(const std::string& path);
    ~DafFile();
    DafFile(const DafFile&) = delete;
    DafFile& operator=(const DafFile&) = delete;

    const std::string& path() const { return m_path; }
    /// File identification word, e.g. "DAF/SPK" or "NAIF/DAF" (old files).
    const std::string& id_word() const { return m_id_word; }
    const std::string& internal_name() const { return m_internal_name; }
    ByteOrder byte_order() const { return m_byte_order; }
    int nd() const { return m_nd; }
    int ni() const { return m_ni; }
    std::size_t size_bytes() const { return m_size; }
    const std::vector<DafArray>& arrays() const { return m_arrays; }

    /// The comment area (records 2 .. FWARD-1), NUL turned into newlines, up to the EOT mark.
    std::string comments() const;

    /// Reads the double at 1-based DAF word address `address`. Throws if outside the file.
    double read_double(std::int64_t address) const;
    /// Reads `count` doubles starting at 1-based address `first` into `out`.
    void read_doubles(std::int64_t first, std::size_t count, double* out) const;
    /// A pointer to the raw bytes of `count` doubles at `first` (bounds-checked).
    const unsigned char* raw(std::int64_t first, std::size_t count) const;
    bool native_order() const { return m_native; }

private:
    void fail(const std::string& what) const;
    std::int32_t read_int_at(std::size_t byte_offset) const;
    double read_double_at(std::size_t byte_offset) const;

    std::string m_path;
    std::string m_id_word;
    std::string m_internal_name;
    ByteOrder m_byte_order = ByteOrder::little_endian;
    bool m_native = true;
    int m_nd = 0;
    int m_ni = 0;
    int m_fward = 0;
    int m_bward = 0;
    int m_free = 0;
    const unsigned char* m_data = nullptr;
    std::size_t m_size = 0;
    std::vector<DafArray> m_arrays;
};

}  // namespace aga::ephemeris
