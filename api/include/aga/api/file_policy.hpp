#pragma once
// Which files a job spec may name. Over HTTP a spec is written by a remote client, so
// the daemon never opens a server path it names unless `agad --data-dir DIR` allows names
// relative to DIR; `aga run` reads local paths (the user's own machine). Every file-taking key
// (aerodynamics `file`, tabulated atmosphere `file`, waverider `databases.*_file`, DSMC
// `surface_file`/`dump_file`, mesh `geometry.path`) reads through read_spec_file, and the spec's
// normalised form carries the content inline, so a stored job re-runs without touching files.
//
// The policy is a value the caller passes (ValidationContext::files, JobContext::files); the
// readers reach it through their Reader's context.

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace aga::api {

struct FilePolicy {
    enum class Mode { refuse, local, data_dir };
    Mode mode = Mode::refuse;
    std::string data_dir;  // canonical absolute path, without a trailing '/' (Mode::data_dir)
    // Files larger than this are refused before any byte is read.
    std::size_t max_file_bytes = std::size_t{64} << 20;

    static FilePolicy refuse() { return {}; }
    static FilePolicy local(std::size_t max_bytes = std::size_t{64} << 20) {
        return {Mode::local, {}, max_bytes};
    }
    // Throws std::runtime_error when `dir` is not an existing directory.
    static FilePolicy within(const std::string& dir, std::size_t max_bytes = std::size_t{64} << 20);

    nlohmann::json describe() const;  // for /v1/version
};

// Reads the file `name` given at `field` under `policy`. Throws ValidationError naming the field.
// Only regular files are read (a FIFO or a device is refused without blocking); the size is
// checked before reading. Under Mode::data_dir, `name` must be relative, without "..", and must
// resolve (symlinks included) to a regular file inside the data folder; every failure there has
// the same message, so an answer never tells whether a path outside the folder exists. Under
// Mode::refuse the message names the field and `inline_hint` (how to give the content inline).
std::string read_spec_file(const FilePolicy& policy, const std::string& name, const std::string& field,
                           const std::string& inline_hint);

// The regular files directly in the folder `name` given at `field` whose names end in `suffix`
// (hidden files skipped), as names to pass to read_spec_file ("name/file"), sorted. The folder is
// checked as read_spec_file checks a file (under Mode::data_dir: relative, without "..", resolving
// inside the data folder, one message for every failure; Mode::refuse: refused naming
// `inline_hint`). More than `max_files` matching files, or none, is an error naming the field.
std::vector<std::string> list_spec_folder(const FilePolicy& policy, const std::string& name,
                                          const std::string& field, const std::string& suffix,
                                          std::size_t max_files, const std::string& inline_hint);

// RFC 4648 base64 (padding optional, whitespace ignored); std::invalid_argument on a bad character.
std::string decode_base64(const std::string& text);

}  // namespace aga::api
