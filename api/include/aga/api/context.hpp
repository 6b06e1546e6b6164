#pragma once
// What a spec reader needs besides the spec: which files it may open, how much work it may ask
// for, the ephemeris that resolves epochs, and (for the schema generator) where to note what it
// read. A reader never builds a model (aga/models.hpp), and reads nothing of one: what only a
// built model gives is completed on the settings (simulate_spec.hpp, complete_control). The context is an
// argument of every reader, from validate_job down to each Reader (spec_reader.hpp), so that two validations
// on one thread, or one validation nested in another (a sweep's base job), cannot see each other's settings.

#include <functional>

#include "aga/api/file_policy.hpp"
#include "aga/api/limits.hpp"

namespace aga::ephemeris {
class Ephemeris;
}

namespace aga::api {

class SchemaTrace;  // api/src/schema_trace.hpp

struct ValidationContext {
    FilePolicy files = FilePolicy::refuse();  // what a file-taking key may read
    JobLimits limits;                         // the counts a spec may ask for (agad's flags)
    // The kernels loaded by `agad --kernels` / `aga --kernels`; null: the built-in ephemeris.
    const aga::ephemeris::Ephemeris* ephemeris = nullptr;
    // Where the Readers note what they checked (schema generation); null: nothing is noted.
    SchemaTrace* schema_trace = nullptr;

    // The same context for a job validated inside another (a sweep's base and cases): its spec
    // has its own type's schema, so it is not noted into the outer type's.
    ValidationContext nested() const {
        ValidationContext c = *this;
        c.schema_trace = nullptr;
        return c;
    }
};

}  // namespace aga::api
