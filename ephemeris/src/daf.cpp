#include "aga/ephemeris/daf.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <set>

#include "aga/ephemeris/errors.hpp"

namespace aga::ephemeris {

namespace {

constexpr std::size_t record_bytes = 1024;  // DAF RR: every record is 1024 bytes (128 doubles)

std::string trim_right(std::string s) {
    while (!s.empty() && (s.back() == ' ' || s.back() == '\0')) s.pop_back();
    return s;
}

// Names in a DAF are printable ASCII (DAF RR); any other byte is shown as \xHH, so that a
// corrupt name cannot break JSON output (a non-UTF-8 byte makes the JSON writer throw, and
// `aga kernels` would abort).
std::string printable(const std::string& s) {
    static const char hex[] = "0123456789ABCDEF";
    std::string out;
    for (const char ch : s) {
        const auto c = static_cast<unsigned char>(ch);
        if (c >= 0x20 && c < 0x7F) {
            out.push_back(ch);
        } else {
            out += "\\x";
            out.push_back(hex[c >> 4]);
            out.push_back(hex[c & 15]);
        }
    }
    return out;
}

template <typename T>
T byteswap_value(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(&v, b, sizeof(T));
    return v;
}

}  // namespace

void DafFile::fail(const std::string& what) const {
    throw KernelFormatError("DAF file '" + m_path + "': " + what);
}

DafFile::DafFile(const std::string& path) : m_path(path) {
    // O_NONBLOCK: opening a FIFO must not wait for a writer (it is refused just below).
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) fail(std::string("cannot open: ") + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) != 0) {
        ::close(fd);
        fail("cannot stat");
    }
    if (!S_ISREG(st.st_mode)) {
        ::close(fd);
        fail("not a regular file");
    }
    m_size = static_cast<std::size_t>(st.st_size);
    if (m_size < record_bytes) {
        ::close(fd);
        fail("truncated: " + std::to_string(m_size) + " bytes, shorter than the 1024-byte file record");
    }
    void* map = ::mmap(nullptr, m_size, PROT_READ, MAP_PRIVATE, fd, 0);
    ::close(fd);
    if (map == MAP_FAILED) fail(std::string("cannot map: ") + std::strerror(errno));
    m_data = static_cast<const unsigned char*>(map);

    try {
        // File record layout (DAF RR, "The File Record"): LOCIDW[8] ND NI LOCIFN[60] FWARD BWARD
        // FREE LOCFMT[8] PRENUL[603] FTPSTR[28] PSTNUL[297].
        m_id_word = trim_right(std::string(reinterpret_cast<const char*>(m_data), 8));
        if (m_id_word.rfind("DAF/", 0) != 0 && m_id_word != "NAIF/DAF")
            fail("not a DAF file (identification word '" + printable(m_id_word) + "')");
        std::string fmt(reinterpret_cast<const char*>(m_data + 88), 8);
        if (fmt == "LTL-IEEE") {
            m_byte_order = ByteOrder::little_endian;
        } else if (fmt == "BIG-IEEE") {
            m_byte_order = ByteOrder::big_endian;
        } else if (fmt == "VAX-GFLT" || fmt == "VAX-DFLT" || fmt == "PC-IEEE?") {
            fail("unsupported binary format '" + printable(fmt) + "'");
        } else {
            // Pre-1997 files carry no LOCFMT; ND of an SPK/CK is 2, so the order in which ND reads
            // as a small positive number is the file's order.
            std::int32_t le = 0;
            std::memcpy(&le, m_data + 8, 4);
            if (std::endian::native == std::endian::big) le = byteswap_value(le);
            m_byte_order = (le >= 1 && le <= 124) ? ByteOrder::little_endian : ByteOrder::big_endian;
        }
        m_native = (m_byte_order == ByteOrder::little_endian) == (std::endian::native == std::endian::little);
        // FTP validation string: if present and damaged, the file went through an ASCII transfer.
        static const char ftp[] = "FTPSTR:\r:\n:\r\n:\r\0:\x81:\x10\xce:ENDFTP";
        if (std::memcmp(m_data + 699, "FTPSTR:", 7) == 0 && std::memcmp(m_data + 699, ftp, 28) != 0)
            fail("FTP validation string damaged (file transferred in ASCII mode?)");

        m_nd = read_int_at(8);
        m_ni = read_int_at(12);
        m_internal_name = printable(trim_right(std::string(reinterpret_cast<const char*>(m_data + 16), 60)));
        m_fward = read_int_at(76);
        m_bward = read_int_at(80);
        m_free = read_int_at(84);
        if (m_nd < 0 || m_nd > 124 || m_ni < 2 || m_ni > 250 || m_nd + (m_ni + 1) / 2 > 125)
            fail("corrupt file record: ND=" + std::to_string(m_nd) + " NI=" + std::to_string(m_ni));
        const std::size_t n_records = m_size / record_bytes;
        if (m_fward < 2 || static_cast<std::size_t>(m_fward) > n_records)
            fail("corrupt or truncated: first summary record " + std::to_string(m_fward) +
                 " but the file has " + std::to_string(n_records) + " records");

        // Walk the summary records (DAF RR, "Summary Records"): NEXT, PREV, NSUM then summaries of
        // SS = ND + (NI+1)/2 doubles; the name record follows each summary record.
        const int ss = m_nd + (m_ni + 1) / 2;
        const int nc = 8 * ss;
        std::set<int> visited;
        int rec = m_fward;
        while (rec != 0) {
            if (rec < 2 || static_cast<std::size_t>(rec) + 1 > n_records)
                fail("truncated or corrupt: summary record " + std::to_string(rec) +
                     " (and its name record) lies beyond the " + std::to_string(n_records) +
                     " records of the file");
            if (!visited.insert(rec).second)
                fail("corrupt: summary record list loops at record " + std::to_string(rec));
            const std::size_t base = (static_cast<std::size_t>(rec) - 1) * record_bytes;
            const double next = read_double_at(base);
            const double nsum_d = read_double_at(base + 16);
            if (!std::isfinite(next) || !std::isfinite(nsum_d) || nsum_d < 0 || nsum_d > 125.0 / ss ||
                next < 0 || next > static_cast<double>(n_records))
                fail("corrupt summary record " + std::to_string(rec));
            const int nsum = static_cast<int>(nsum_d);
            for (int i = 0; i < nsum; ++i) {
                DafArray a;
                const std::size_t off = base + 24 + static_cast<std::size_t>(i) * ss * 8;
                for (int k = 0; k < m_nd; ++k) a.doubles.push_back(read_double_at(off + 8 * k));
                for (int k = 0; k < m_ni; ++k) a.integers.push_back(read_int_at(off + 8 * m_nd + 4 * k));
                const std::size_t name_off = base + record_bytes + static_cast<std::size_t>(i) * nc;
                a.name =
                    printable(trim_right(std::string(reinterpret_cast<const char*>(m_data + name_off), nc)));
                m_arrays.push_back(std::move(a));
            }
            rec = static_cast<int>(next);
        }
    } catch (...) {
        ::munmap(const_cast<unsigned char*>(m_data), m_size);
        m_data = nullptr;
        throw;
    }
}

DafFile::~DafFile() {
    if (m_data) ::munmap(const_cast<unsigned char*>(m_data), m_size);
}

std::int32_t DafFile::read_int_at(std::size_t off) const {
    if (off + 4 > m_size) fail("read past the end of the file at byte " + std::to_string(off));
    std::int32_t v;
    std::memcpy(&v, m_data + off, 4);
    return m_native ? v : byteswap_value(v);
}

double DafFile::read_double_at(std::size_t off) const {
    if (off + 8 > m_size) fail("read past the end of the file at byte " + std::to_string(off));
    double v;
    std::memcpy(&v, m_data + off, 8);
    return m_native ? v : byteswap_value(v);
}

const unsigned char* DafFile::raw(std::int64_t first, std::size_t count) const {
    if (first < 1) fail("array address " + std::to_string(first) + " below 1");
    const std::size_t off = static_cast<std::size_t>(first - 1) * 8;
    if (off + count * 8 > m_size || off + count * 8 < off)
        fail("truncated: words " + std::to_string(first) + ".." +
             std::to_string(first + static_cast<std::int64_t>(count) - 1) +
             " lie beyond the end of the file (" + std::to_string(m_size) + " bytes)");
    return m_data + off;
}

double DafFile::read_double(std::int64_t address) const {
    double v;
    read_doubles(address, 1, &v);
    return v;
}

void DafFile::read_doubles(std::int64_t first, std::size_t count, double* out) const {
    const unsigned char* p = raw(first, count);
    std::memcpy(out, p, count * 8);
    if (!m_native)
        for (std::size_t i = 0; i < count; ++i) out[i] = byteswap_value(out[i]);
}

std::string DafFile::comments() const {
    // Comment area (DAF RR, "The Comment Area"): records 2..FWARD-1, 1000 characters used per
    // record, NUL ends a line and EOT (ASCII 4) ends the comments.
    std::string out;
    for (int rec = 2; rec < m_fward; ++rec) {
        const std::size_t base = (static_cast<std::size_t>(rec) - 1) * record_bytes;
        if (base + 1000 > m_size) fail("truncated comment area at record " + std::to_string(rec));
        for (std::size_t i = 0; i < 1000; ++i) {
            const char c = static_cast<char>(m_data[base + i]);
            if (c == '\x04') return out;
            out.push_back(c == '\0' ? '\n' : c);
        }
    }
    return out;
}

}  // namespace aga::ephemeris
