#pragma once
// What a spec reader needs besides the spec: which files it may open, how much work it may ask
// for, the ephemeris that resolves epochs, whether it may build aerodynamic models, and (for the
// schema generator) where to note what it read. The context is an argument of every reader, from
// validate_job down to each Reader (spec_reader.hpp), so that two validations on one thread, or
// one validation nested in another (a sweep's base job), cannot see each other's settings.

#include <functional>

#include "aga/api/file_policy.hpp"
#include "aga/api/limits.hpp"

namespace aga::ephemeris {
class Ephemeris;
}

namespace aga::api {

class SchemaTrace;  // api/src/schema_trace.hpp

// Whether a reader builds the aerodynamic models a spec describes (a waverider's panel-method
// database, seconds to a minute for a fine mesh) or only checks their inputs. agad validates a
// POST with `defer` so that its HTTP threads never build a model (docs/reliability.md); the
// worker validates the stored job again with `build` before it runs.
enum class ModelBuilds { build, defer };

struct ValidationContext {
    FilePolicy files = FilePolicy::refuse();  // what a file-taking key may read
    JobLimits limits;                         // the counts a spec may ask for (agad's flags)
    // The kernels loaded by `agad --kernels` / `aga --kernels`; null: the built-in ephemeris.
    const aga::ephemeris::Ephemeris* ephemeris = nullptr;
    ModelBuilds models = ModelBuilds::build;
    // Receives the fraction done of a model build and may throw to stop it (a run's
    // cancellation); empty: builds report nowhere.
    std::function<void(double)> build_progress;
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
