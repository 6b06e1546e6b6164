#include "aga/api/file_policy.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "aga/api/job.hpp"

namespace aga::api {

namespace {

std::string canonical(const std::string& path) {
    char buf[PATH_MAX];
    if (!::realpath(path.c_str(), buf)) return {};
    return buf;
}

// Open without following a final symlink nor blocking on a FIFO, check it is a regular file
// small enough, then read it whole. `describe` turns a failure into the message to throw.
struct Opened {
    int fd = -1;
    ~Opened() {
        if (fd >= 0) ::close(fd);
    }
};

// `name` under the data folder: relative, without a ".." component, and resolving (symlinks
// followed) to a path inside the folder (or, with `folder_itself`, the folder); else the error
// naming `field` (`not_in_folder` for every failure after the name's own form).
std::string inside_data_folder(const FilePolicy& policy, const std::string& name, const std::string& field,
                               const std::string& not_in_folder, bool folder_itself) {
    if (name.front() == '/')
        throw ValidationError(field, "'" + field + "' must be a name relative to the data folder");
    std::size_t start = 0;
    while (start <= name.size()) {
        const std::size_t end = std::min(name.find('/', start), name.size());
        if (name.compare(start, end - start, "..") == 0 && end - start == 2)
            throw ValidationError(field, "'" + field + "' must not contain '..'");
        start = end + 1;
    }
    const std::string resolved = canonical(policy.data_dir + "/" + name);
    const bool is_folder = folder_itself && !resolved.empty() && resolved == policy.data_dir;
    if (!is_folder && (resolved.size() <= policy.data_dir.size() + 1 ||
                       resolved.compare(0, policy.data_dir.size() + 1, policy.data_dir + "/") != 0))
        throw ValidationError(field, not_in_folder);
    return resolved;
}

}  // namespace

FilePolicy FilePolicy::within(const std::string& dir, std::size_t max_bytes) {
    const std::string c = canonical(dir);
    struct stat st {};
    if (c.empty() || ::stat(c.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
        throw std::runtime_error("--data-dir '" + dir + "' is not a directory");
    FilePolicy p;
    p.mode = Mode::data_dir;
    p.data_dir = c == "/" ? std::string() : c;
    p.max_file_bytes = max_bytes;
    return p;
}

nlohmann::json FilePolicy::describe() const {
    const char* m = mode == Mode::refuse ? "refuse" : mode == Mode::local ? "local" : "data_dir";
    return {{"mode", m}, {"max_file_bytes", max_file_bytes}};
}

std::string read_spec_file(const FilePolicy& policy, const std::string& name, const std::string& field,
                           const std::string& inline_hint) {
    if (policy.mode == FilePolicy::Mode::refuse)
        throw ValidationError(
            field, "'" + field + "': this service does not read files named by a spec" +
                       (inline_hint.empty() ? std::string() : "; give " + inline_hint + " instead") +
                       " (an agad started with --data-dir DIR reads names relative to DIR)");
    if (name.empty() || name.find('\0') != std::string::npos)
        throw ValidationError(field, "'" + field + "' must be a non-empty file name");

    std::string path = name;
    // Under the data folder every failure below says the same, whatever the cause.
    const std::string not_in_folder = "'" + field +
                                      "': no regular file of that name in the data folder (names are "
                                      "relative to agad's --data-dir, without '..')";
    if (policy.mode == FilePolicy::Mode::data_dir)
        path = inside_data_folder(policy, name, field, not_in_folder, false);
    const bool folder = policy.mode == FilePolicy::Mode::data_dir;
    auto fail = [&](const std::string& local_message) -> std::string {
        throw ValidationError(field, folder ? not_in_folder : "'" + field + "': " + local_message);
    };

    Opened f;
    f.fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC | (folder ? O_NOFOLLOW : 0));
    if (f.fd < 0) return fail("cannot open '" + name + "': " + std::strerror(errno));
    struct stat st {};
    if (::fstat(f.fd, &st) != 0) return fail("cannot read '" + name + "': " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) return fail("'" + name + "' is not a regular file");
    if (static_cast<unsigned long long>(st.st_size) > policy.max_file_bytes)
        throw ValidationError(field, "'" + field + "': the file has " + std::to_string(st.st_size) +
                                         " bytes; at most " + std::to_string(policy.max_file_bytes) +
                                         " are read");
    std::string text(static_cast<std::size_t>(st.st_size), '\0');
    std::size_t got = 0;
    while (got < text.size()) {
        const ssize_t n = ::read(f.fd, text.data() + got, text.size() - got);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) return fail("cannot read '" + name + "': " + std::strerror(errno));
        if (n == 0) break;  // shrank while reading
        got += static_cast<std::size_t>(n);
    }
    text.resize(got);
    return text;
}

std::vector<std::string> list_spec_folder(const FilePolicy& policy, const std::string& name,
                                          const std::string& field, const std::string& suffix,
                                          std::size_t max_files, const std::string& inline_hint) {
    if (policy.mode == FilePolicy::Mode::refuse)
        throw ValidationError(
            field, "'" + field + "': this service does not read folders named by a spec" +
                       (inline_hint.empty() ? std::string() : "; give " + inline_hint + " instead") +
                       " (an agad started with --data-dir DIR reads names relative to DIR)");
    if (name.empty() || name.find('\0') != std::string::npos)
        throw ValidationError(field, "'" + field + "' must be a non-empty folder name");
    const bool folder = policy.mode == FilePolicy::Mode::data_dir;
    const std::string not_in_folder = "'" + field +
                                      "': no folder of that name in the data folder (names are "
                                      "relative to agad's --data-dir, without '..')";
    std::string path = name;
    // The data folder itself is allowed: its name is "." (or "./").
    if (folder) path = inside_data_folder(policy, name, field, not_in_folder, true);
    DIR* dir = ::opendir(path.c_str());
    if (!dir)
        throw ValidationError(field, folder ? not_in_folder
                                            : "'" + field + "': cannot open the folder '" + name +
                                                  "': " + std::strerror(errno));
    std::vector<std::string> out;
    std::string prefix = name;
    while (!prefix.empty() && prefix.back() == '/') prefix.pop_back();
    bool too_many = false;
    while (const dirent* e = ::readdir(dir)) {
        const std::string f = e->d_name;
        if (f.empty() || f.front() == '.' || f.size() < suffix.size() ||
            f.compare(f.size() - suffix.size(), suffix.size(), suffix) != 0)
            continue;
        struct stat st {};
        // Regular files only, not following a final symlink under the data folder (as read_spec_file).
        const std::string full = path + "/" + f;
        if ((folder ? ::lstat(full.c_str(), &st) : ::stat(full.c_str(), &st)) != 0 || !S_ISREG(st.st_mode))
            continue;
        if (out.size() == max_files) {
            too_many = true;
            break;
        }
        out.push_back(prefix + "/" + f);
    }
    ::closedir(dir);
    if (too_many)
        throw ValidationError(field, "'" + field + "': the folder has more than " +
                                         std::to_string(max_files) + " '" + suffix + "' files");
    if (out.empty()) throw ValidationError(field, "'" + field + "': the folder has no '" + suffix + "' file");
    std::sort(out.begin(), out.end());
    return out;
}

std::string decode_base64(const std::string& text) {
    std::string out;
    out.reserve(text.size() / 4 * 3);
    unsigned buffer = 0;
    int bits = 0;
    bool padding = false;
    for (const char ch : text) {
        int v;
        if (ch >= 'A' && ch <= 'Z')
            v = ch - 'A';
        else if (ch >= 'a' && ch <= 'z')
            v = ch - 'a' + 26;
        else if (ch >= '0' && ch <= '9')
            v = ch - '0' + 52;
        else if (ch == '+' || ch == '-')
            v = 62;
        else if (ch == '/' || ch == '_')
            v = 63;
        else if (ch == '=') {
            padding = true;
            continue;
        } else if (ch == ' ' || ch == '\n' || ch == '\r' || ch == '\t')
            continue;
        else
            throw std::invalid_argument("not base64 (a character outside A-Z a-z 0-9 + / =)");
        if (padding) throw std::invalid_argument("not base64 (data after '=')");
        buffer = (buffer << 6) | static_cast<unsigned>(v);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out.push_back(static_cast<char>((buffer >> bits) & 0xFF));
        }
    }
    return out;
}

}  // namespace aga::api
