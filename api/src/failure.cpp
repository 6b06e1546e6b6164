#include "aga/api/failure.hpp"

#include "aga/api/errors.hpp"
#include "aga/api/job.hpp"

namespace aga::api {

Failure classify_failure(std::exception_ptr e, const std::string& internal_message) {
    Failure f;
    try {
        std::rethrow_exception(e);
    } catch (const ValidationError& x) {
        f.kind = Failure::Kind::validation;
        f.code = "invalid_spec";
        f.message = f.detail = x.what();
        f.field = x.field();
    } catch (const Cancelled& x) {
        f.kind = Failure::Kind::cancelled;
        f.code = "cancelled";
        f.message = "cancelled by request";
        f.detail = x.what();
    } catch (const RunError& x) {
        // The one failure whose message is written for users (errors.hpp).
        f.kind = Failure::Kind::run_failed;
        f.code = "run_failed";
        f.message = f.detail = x.what();
    } catch (const std::exception& x) {
        f.code = "internal_error";
        f.message = internal_message;
        f.detail = x.what();
    } catch (...) {
        f.code = "internal_error";
        f.message = internal_message;
        f.detail = "non-standard exception";
    }
    return f;
}

}  // namespace aga::api
