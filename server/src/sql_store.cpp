// The job store's state machine (sql_store.hpp), once for both dialects. Each transition is one
// transaction on one session; the dialects differ only where the port says (sql_port.hpp):
// placeholders, the row locks ({for_update}, {skip_locked}), the lease clock ({now}), function
// names ({greatest}), two filter predicates, durability of a task's cycle and the connections.
#include "aga/server/sql_store.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <random>

#include "aga/server/log.hpp"
#include "migrations.hpp"
#include "sql_port.hpp"
#include "store_health.hpp"

namespace aga::server {

// ---- SqlRows ----

const SqlValue& SqlRows::at(std::size_t r, int c) const { return rows.at(r).at(static_cast<std::size_t>(c)); }

bool SqlRows::is_null(std::size_t r, int c) const { return std::holds_alternative<std::monostate>(at(r, c)); }

std::string SqlRows::text(std::size_t r, int c) const {
    const SqlValue& v = at(r, c);
    if (const auto* s = std::get_if<std::string>(&v)) return *s;
    if (const auto* b = std::get_if<SqlBlob>(&v)) return b->bytes;
    if (const auto* i = std::get_if<long long>(&v)) return std::to_string(*i);
    if (const auto* d = std::get_if<double>(&v)) {
        char buf[64];
        const auto res = std::to_chars(buf, buf + sizeof buf, *d);
        return std::string(buf, res.ptr);
    }
    return {};
}

std::optional<std::string> SqlRows::opt_text(std::size_t r, int c) const {
    if (is_null(r, c)) return std::nullopt;
    return text(r, c);
}

long long SqlRows::int64(std::size_t r, int c) const {
    const SqlValue& v = at(r, c);
    if (const auto* i = std::get_if<long long>(&v)) return *i;
    if (const auto* d = std::get_if<double>(&v)) return static_cast<long long>(*d);
    if (const auto* s = std::get_if<std::string>(&v)) return std::atoll(s->c_str());
    return 0;
}

std::optional<long long> SqlRows::opt_int64(std::size_t r, int c) const {
    if (is_null(r, c)) return std::nullopt;
    return int64(r, c);
}

double SqlRows::real(std::size_t r, int c) const {
    const SqlValue& v = at(r, c);
    if (const auto* d = std::get_if<double>(&v)) return *d;
    if (const auto* i = std::get_if<long long>(&v)) return static_cast<double>(*i);
    if (const auto* s = std::get_if<std::string>(&v)) return std::strtod(s->c_str(), nullptr);
    return 0.0;
}

namespace {

// A transaction on a session; the destructor rolls back anything not committed (an exception
// or an early return on the way).
class Tx {
public:
    explicit Tx(SqlSession& s, bool relaxed = false) : m_s(s) { s.begin(relaxed); }
    ~Tx() {
        if (!m_done) m_s.rollback();
    }
    Tx(const Tx&) = delete;
    Tx& operator=(const Tx&) = delete;
    void commit() {
        m_done = true;
        m_s.commit();
    }

private:
    SqlSession& m_s;
    bool m_done = false;
};

// Runs `f` (a whole transaction, which rolled back when it threw) again after an SqlError of
// `kind`, at most `tries` times in all. PostgreSQL aborts one of two transactions that deadlock
// or fail to serialise, and its documentation advises running it again; two hosts taking the
// same new idempotency key at once see one INSERT fail on the unique index, and the retry finds
// the other's job.
template <class F>
auto retry_on(SqlError::Kind kind, int tries, F&& f) -> decltype(f()) {
    for (int n = 1;; ++n) {
        try {
            return f();
        } catch (const SqlError& e) {
            if (e.kind != kind || n >= tries) throw;
        }
    }
}

std::string new_job_id() {
    static std::mutex mutex;
    static std::mt19937_64 rng{std::random_device{}()};
    std::lock_guard lock(mutex);
    static const char* hex = "0123456789abcdef";
    std::string id;
    for (int w = 0; w < 2; ++w) {
        std::uint64_t v = rng();
        for (int i = 0; i < 16; ++i, v >>= 4) id.push_back(hex[v & 0xf]);
    }
    return id;
}

const char* k_job_columns =
    "id, type, name, status, progress, created_at, started_at, finished_at, attempts, error_code, "
    "error_message, job, host_id, lease_expires_at, executor, executor_ref";

JobRecord read_job(const SqlRows& r, std::size_t row, bool with_document) {
    JobRecord j;
    j.id = r.text(row, 0);
    j.type = r.text(row, 1);
    j.name = r.opt_text(row, 2);
    j.status = stored_status(r.text(row, 3));
    j.progress = r.real(row, 4);
    j.created_at_ms = r.int64(row, 5);
    j.started_at_ms = r.opt_int64(row, 6);
    j.finished_at_ms = r.opt_int64(row, 7);
    j.attempts = static_cast<int>(r.int64(row, 8));
    j.error_code = r.opt_text(row, 9);
    j.error_message = r.opt_text(row, 10);
    if (with_document) j.job = json::parse(r.text(row, 11));
    j.host_id = r.opt_text(row, 12);
    j.lease_expires_at_ms = r.opt_int64(row, 13);
    j.executor = r.opt_text(row, 14);
    j.executor_ref = r.opt_text(row, 15);
    return j;
}

TaskInfo read_task(const SqlRows& r, std::size_t row, bool with_result) {
    TaskInfo t;
    t.index = static_cast<int>(r.int64(row, 0));
    t.status = stored_status(r.text(row, 1));
    t.attempt = static_cast<int>(r.int64(row, 2));
    t.started_at_ms = r.opt_int64(row, 3);
    t.finished_at_ms = r.opt_int64(row, 4);
    t.error = r.opt_text(row, 5);
    if (with_result) t.result = r.opt_text(row, 6);
    return t;
}

std::optional<std::string> job_name(const json& job) {
    if (job.contains("name") && job["name"].is_string()) return job["name"].get<std::string>();
    return std::nullopt;
}

// An indexed result column's value as a parameter (aga/api/job_index.hpp: the job type says
// what the columns hold; the store only writes them).
SqlParam column_value(const aga::api::ResultIndex& index, const std::string& name) {
    const auto it = index.columns.find(name);
    if (it == index.columns.end() || it->is_null()) return std::nullopt;
    if (it->is_string()) return it->get<std::string>();
    return it->get<double>();
}

SqlParam summary_value(const aga::api::ResultIndex& index) {
    if (index.summary.is_null()) return std::nullopt;
    return index.summary.dump();
}

// The shared migration steps (migrations.hpp) on a session inside the step's transaction.
class SessionMigrationDb final : public MigrationDb {
public:
    SessionMigrationDb(SqlSession& s, const Dialect& d) : m_s(s), m_dialect(d) {}
    const Dialect& dialect() const override { return m_dialect; }
    void exec(const std::string& sql) override { m_s.exec(sql); }
    std::vector<std::string> result_ids() override {
        std::vector<std::string> ids;
        const SqlRows r = m_s.query("SELECT job_id FROM results");
        for (std::size_t i = 0; i < r.size(); ++i) ids.push_back(r.text(i, 0));
        return ids;
    }
    std::optional<std::pair<std::string, std::string>> result_row(const std::string& job_id) override {
        const SqlRows r = m_s.query(
            "SELECT j.job, r.document FROM results r JOIN jobs j ON j.id = r.job_id WHERE r.job_id = $1",
            {job_id});
        if (r.empty()) return std::nullopt;
        return std::pair{r.text(0, 0), r.text(0, 1)};
    }
    void write_index(const std::string& job_id, const aga::api::ResultIndex& index) override {
        const auto& columns = aga::api::indexed_result_columns();
        std::string sql = "UPDATE results SET summary = $1";
        std::vector<SqlParam> params{summary_value(index)};
        for (const auto& col : columns) {
            params.push_back(column_value(index, col.name));
            sql += ", " + col.name + " = $" + std::to_string(params.size());
        }
        params.push_back(job_id);
        sql += " WHERE job_id = $" + std::to_string(params.size());
        m_s.query(sql, params);
    }
    void write_outcome(const std::string& job_id, const std::string& outcome) override {
        m_s.query("UPDATE results SET outcome = $1 WHERE job_id = $2", {outcome, job_id});
    }

private:
    SqlSession& m_s;
    const Dialect& m_dialect;
};

// Ends the job's open run with `outcome` (succeeded, failed, cancelled, interrupted, crashed,
// lease_expired: docs/api.md's runs).
void close_run(SqlSession& s, const std::string& id, std::string_view outcome) {
    s.query("UPDATE job_runs SET ended_at = $1, outcome = $2 WHERE job_id = $3 AND ended_at IS NULL",
            {now_ms(), outcome, id});
}

// The placeholders every statement may use besides the dialect's: the statuses' names, quoted.
const std::vector<std::pair<std::string, std::string>>& status_tokens() {
    static const auto tokens = [] {
        std::vector<std::pair<std::string, std::string>> t;
        for (Status s :
             {Status::queued, Status::running, Status::succeeded, Status::failed, Status::cancelled})
            t.emplace_back("{" + to_string(s) + "}", "'" + to_string(s) + "'");
        return t;
    }();
    return tokens;
}

}  // namespace

enum class SqlStore::Scope {
    expired,   // the lease expired (its host died, hung or lost the store)
    own_host,  // held under this host's id: an earlier life of this host left it
    all,       // every running one (a store with one host, restarted)
};

SqlStore::SqlStore(std::unique_ptr<SqlPort> port, StoreOptions options)
    : m_health(std::make_unique<StoreHealth>(port->kind())),
      m_port(with_health(std::move(port), *m_health)),
      m_options(std::move(options)) {
    migrate(m_options.migrate_to > 0 ? m_options.migrate_to : latest_schema_version());
}

SqlStore::~SqlStore() = default;

std::string SqlStore::kind() const { return m_port->kind(); }

json SqlStore::availability() const { return m_health->describe(); }

bool SqlStore::available() const { return m_health->up(); }

void SqlStore::probe() { m_port->reader()->query("SELECT 1"); }

std::string SqlStore::sql(std::string_view text) const {
    std::string out;
    out.reserve(text.size() + 32);
    for (std::size_t i = 0; i < text.size();) {
        if (text[i] == '{') {
            if (text.compare(i, 5, "{now}") == 0) {
                out += m_port->lease_clock();
                i += 5;
                continue;
            }
            bool replaced = false;
            for (const auto& [token, value] : status_tokens()) {
                if (text.compare(i, token.size(), token) == 0) {
                    out += value;
                    i += token.size();
                    replaced = true;
                    break;
                }
            }
            if (replaced) continue;
        }
        out += text[i++];
    }
    return m_port->dialect().sql(out);
}

int Store::latest_schema_version() { return migrations().back().version; }

int SqlStore::schema_version() {
    const auto s = m_port->reader();
    return static_cast<int>(s->query("SELECT COALESCE(MAX(version), 0) FROM schema_migrations").int64(0, 0));
}

void SqlStore::migrate(int target) {
    const auto s = m_port->writer();
    // A second host starting at the same moment waits here and then finds the schema current.
    m_port->lock_migrations(*s);
    struct Unlock {
        SqlPort& port;
        SqlSession& session;
        ~Unlock() { port.unlock_migrations(session); }
    } unlock{*m_port, *s};
    s->exec(
        sql("CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, description TEXT "
            "NOT NULL, applied_at {millis} NOT NULL)"));
    const int current =
        static_cast<int>(s->query("SELECT COALESCE(MAX(version), 0) FROM schema_migrations").int64(0, 0));
    if (current > latest_schema_version())
        throw StoreError("database schema version " + std::to_string(current) + " is newer than this agad (" +
                         std::to_string(latest_schema_version()) + ")");
    for (const auto& m : migrations()) {
        if (m.version <= current || m.version > target) continue;
        Tx tx(*s);
        SessionMigrationDb db(*s, m_port->dialect());
        m.apply(db);
        s->query("INSERT INTO schema_migrations (version, description, applied_at) VALUES ($1, $2, $3)",
                 {m.version, m.description, now_ms()});
        tx.commit();
        log_event("store.migrated",
                  {{"version", m.version}, {"description", m.description}, {"kind", kind()}});
    }
}

// ---- submission ----

SubmitOutcome SqlStore::submit(const json& job, const std::optional<std::string>& idempotency_key,
                               const std::string& request_hash, std::size_t max_queue) {
    return submit_many({SubmitRequest{job, idempotency_key, request_hash, {}}}, max_queue).front();
}

std::vector<SubmitOutcome> SqlStore::submit_many(const std::vector<SubmitRequest>& requests,
                                                 std::size_t max_queue) {
    return retry_on(SqlError::Kind::unique, 4, [&] {
        const auto s = m_port->writer();
        Tx tx(*s);
        std::vector<SubmitOutcome> out(requests.size(), SubmitOutcome{SubmitOutcome::Kind::created, {}});
        std::size_t fresh = 0;
        bool refused = false;
        for (std::size_t i = 0; i < requests.size(); ++i) {
            const auto& r = requests[i];
            if (!r.idempotency_key) {
                ++fresh;
                continue;
            }
            const SqlRows k = s->query("SELECT id, request_hash FROM jobs WHERE idempotency_key = $1",
                                       {*r.idempotency_key});
            if (k.empty()) {
                ++fresh;
                continue;
            }
            const bool same = k.opt_text(0, 1).value_or("") == r.request_hash;
            out[i] = {same ? SubmitOutcome::Kind::existing : SubmitOutcome::Kind::key_conflict, k.text(0, 0)};
            refused |= !same;
        }
        // The queue bound is per store, counted at submission (hosts submitting at the same
        // instant may overshoot it by their number, never more).
        const auto queued = static_cast<std::size_t>(
            s->query(sql("SELECT COUNT(*) FROM jobs WHERE status = {queued}")).int64(0, 0));
        if (fresh > 0 && queued + fresh > max_queue) {
            for (auto& o : out)
                if (o.kind == SubmitOutcome::Kind::created) o = {SubmitOutcome::Kind::queue_full, {}};
            return out;  // nothing committed
        }
        if (refused) return out;  // all or nothing: the rollback undoes nothing yet written
        const long long now = now_ms();
        // task_count only for a job with tasks: a plain job is also submitted to a store migrated
        // to a version before the tasks (StoreOptions::migrate_to), where its default is 0.
        const std::string insert_job =
            sql("INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, "
                "idempotency_key, request_hash) VALUES ($1, $2, $3, $4, {queued}, 0, $5, 0, $6, $7)");
        const std::string insert_fanned_out_job = sql(
            "INSERT INTO jobs (id, type, name, job, status, progress, created_at, attempts, "
            "idempotency_key, request_hash, task_count) VALUES ($1, $2, $3, $4, {queued}, 0, $5, 0, $6, $7, "
            "$8)");
        for (std::size_t i = 0; i < requests.size(); ++i) {
            if (out[i].kind != SubmitOutcome::Kind::created) continue;
            const auto& r = requests[i];
            const std::string id = new_job_id();
            std::vector<SqlParam> job_params{id,
                                             r.job.at("type").get<std::string>(),
                                             job_name(r.job),
                                             r.job.dump(),
                                             now,
                                             r.idempotency_key,
                                             r.request_hash};
            if (!r.tasks.empty()) job_params.push_back(r.tasks.size());
            s->query(r.tasks.empty() ? insert_job : insert_fanned_out_job, job_params);
            // In the same transaction: no worker of agad's can claim a task of a job meant for
            // another executor.
            if (r.executor) s->query("UPDATE jobs SET executor = $1 WHERE id = $2", {*r.executor, id});
            // Many cases to a statement: a round trip per case would be most of a large sweep's
            // submission. The index is a literal (a number the store made), the job's id $1.
            constexpr std::size_t k_rows = 200;
            for (std::size_t first = 0; first < r.tasks.size(); first += k_rows) {
                const std::size_t last = std::min(r.tasks.size(), first + k_rows);
                std::string insert = "INSERT INTO tasks (job_id, idx, spec, status) VALUES ";
                std::vector<SqlParam> params{id};
                for (std::size_t k = first; k < last; ++k) {
                    params.push_back(r.tasks[k].dump());
                    insert += (k > first ? ", ($1, " : "($1, ") + std::to_string(k) + ", $" +
                              std::to_string(params.size()) + ", {queued})";
                }
                s->query(sql(insert), params);
            }
            out[i].id = id;
        }
        tx.commit();
        return out;
    });
}

// ---- reads ----

std::optional<JobRecord> SqlStore::get(const std::string& id) {
    const auto s = m_port->reader();
    const SqlRows r = s->query(std::string("SELECT ") + k_job_columns + " FROM jobs WHERE id = $1", {id});
    if (r.empty()) return std::nullopt;
    return read_job(r, 0, true);
}

std::vector<JobRecord> SqlStore::list(const JobFilter& f) {
    const auto s = m_port->reader();
    const SqlRows r =
        s->query(std::string("SELECT ") + k_job_columns +
                     " FROM jobs WHERE (CAST($1 AS TEXT) IS NULL OR status = $1) AND (CAST($2 AS "
                     "TEXT) IS NULL OR type = $2) ORDER BY seq DESC LIMIT $3",
                 {f.status, f.type, f.limit});
    std::vector<JobRecord> out;
    for (std::size_t i = 0; i < r.size(); ++i) out.push_back(read_job(r, i, false));
    return out;
}

std::vector<ResultRow> SqlStore::results(const ResultFilter& f) {
    const auto s = m_port->reader();
    std::string text = "SELECT r.job_id, r.type, r.name, r.body, r.finished_at, r.summary";
    const auto& columns = aga::api::indexed_result_columns();
    for (const auto& c : columns) text += ", r." + c.name;
    text += ", r.outcome, j.seq";
    // {body_matches}: ASCII case-insensitive, as the body index is built; {name_has_prefix}:
    // byte-wise, not LIKE, so '%' and '_' in a name are plain characters.
    text +=
        " FROM results r JOIN jobs j ON j.id = r.job_id"
        " WHERE (CAST($1 AS TEXT) IS NULL OR r.type = $1) AND (CAST($2 AS TEXT) IS NULL OR {body_matches})"
        " AND (CAST($3 AS TEXT) IS NULL OR r.name = $3) AND (CAST($4 AS TEXT) IS NULL OR r.exit_reason = $4)"
        " AND (CAST($6 AS TEXT) IS NULL OR r.outcome = $6)"
        " AND (CAST($7 AS TEXT) IS NULL OR {name_has_prefix})"
        " AND (CAST($8 AS BIGINT) IS NULL OR j.seq < CAST($8 AS BIGINT))"
        " ORDER BY j.seq DESC LIMIT $5";
    const SqlRows r = s->query(
        sql(text), {f.type, f.body, f.name, f.exit_reason, f.limit, f.outcome, f.name_prefix, f.before_seq});
    std::vector<ResultRow> out;
    for (std::size_t i = 0; i < r.size(); ++i) {
        ResultRow row;
        row.job_id = r.text(i, 0);
        row.type = r.text(i, 1);
        row.name = r.opt_text(i, 2);
        row.body = r.opt_text(i, 3);
        row.finished_at_ms = r.int64(i, 4);
        row.summary = r.is_null(i, 5) ? json() : json::parse(r.text(i, 5), nullptr, false);
        row.columns = json::object();
        for (std::size_t k = 0; k < columns.size(); ++k) {
            const int col = static_cast<int>(6 + k);
            if (r.is_null(i, col)) continue;
            if (columns[k].text)
                row.columns[columns[k].name] = r.text(i, col);
            else
                row.columns[columns[k].name] = r.real(i, col);
        }
        if (const int col = static_cast<int>(6 + columns.size()); !r.is_null(i, col))
            row.outcome = r.text(i, col);
        row.seq = r.int64(i, static_cast<int>(7 + columns.size()));
        out.push_back(std::move(row));
    }
    return out;
}

std::optional<std::string> SqlStore::result_document(const std::string& id) {
    const auto s = m_port->reader();
    const SqlRows r = s->query("SELECT document FROM results WHERE job_id = $1", {id});
    if (r.empty()) return std::nullopt;
    return r.text(0, 0);
}

std::optional<std::string> SqlStore::trajectory_blob(const std::string& id, const std::string& pass) {
    const auto s = m_port->reader();
    // The job's own trajectory is in trajectories; the other passes' in pass_trajectories.
    const SqlRows r = pass == "aga"
                          ? s->query("SELECT data FROM trajectories WHERE job_id = $1", {id}, true)
                          : s->query("SELECT data FROM pass_trajectories WHERE job_id = $1 AND pass = $2",
                                     {id, pass}, true);
    if (r.empty()) return std::nullopt;
    return r.text(0, 0);
}

std::size_t SqlStore::count_status(Status status) {
    const auto s = m_port->reader();
    return static_cast<std::size_t>(
        s->query("SELECT COUNT(*) FROM jobs WHERE status = $1", {name_of(status)}).int64(0, 0));
}

json SqlStore::counts_by_type_and_status() {
    const auto s = m_port->reader();
    const SqlRows r = s->query("SELECT type, status, COUNT(*) FROM jobs GROUP BY type, status");
    json out = json::object();
    for (std::size_t i = 0; i < r.size(); ++i) out[r.text(i, 0)][r.text(i, 1)] = r.int64(i, 2);
    return out;
}

json SqlStore::runs(const std::string& id) {
    const auto s = m_port->reader();
    const SqlRows r = s->query(
        "SELECT attempt, outcome, started_at, ended_at, host_id FROM job_runs WHERE job_id = $1 ORDER BY run",
        {id});
    json out = json::array();
    for (std::size_t i = 0; i < r.size(); ++i) {
        json run = {{"attempt", r.int64(i, 0)}, {"started_at_ms", r.int64(i, 2)}};
        run["outcome"] = r.is_null(i, 1) ? json() : json(r.text(i, 1));
        run["ended_at_ms"] = r.is_null(i, 3) ? json() : json(r.int64(i, 3));
        run["host"] = r.is_null(i, 4) ? json() : json(r.text(i, 4));
        out.push_back(std::move(run));
    }
    return out;
}

json SqlStore::counts_by_host() {
    const auto s = m_port->reader();
    const SqlRows r = s->query(sql(
        "SELECT COALESCE(host_id, ''), {running}, COUNT(*) FROM jobs WHERE status = {running} GROUP BY 1 "
        "UNION ALL SELECT COALESCE(host_id, ''), outcome, COUNT(*) FROM job_runs WHERE outcome IS NOT NULL "
        "GROUP BY 1, 2"));
    json out = json::object();
    for (std::size_t i = 0; i < r.size(); ++i) out[r.text(i, 0)][r.text(i, 1)] = r.int64(i, 2);
    return out;
}

std::vector<TaskInfo> SqlStore::tasks(const std::string& job_id, bool with_results) {
    const auto s = m_port->reader();
    const SqlRows r =
        s->query(with_results ? "SELECT idx, status, attempt, started_at, finished_at, error, result "
                                "FROM tasks WHERE job_id = $1 ORDER BY idx"
                              : "SELECT idx, status, attempt, started_at, finished_at, error FROM "
                                "tasks WHERE job_id = $1 ORDER BY idx",
                 {job_id});
    std::vector<TaskInfo> out;
    for (std::size_t i = 0; i < r.size(); ++i) out.push_back(read_task(r, i, with_results));
    return out;
}

std::optional<TaskInfo> SqlStore::task(const std::string& job_id, int index) {
    const auto s = m_port->reader();
    const SqlRows r = s->query(
        "SELECT idx, status, attempt, started_at, finished_at, error, result FROM tasks WHERE job_id = $1 "
        "AND "
        "idx = $2",
        {job_id, index});
    if (r.empty()) return std::nullopt;
    return read_task(r, 0, true);
}

std::vector<std::string> SqlStore::jobs_to_aggregate() {
    const auto s = m_port->reader();
    const SqlRows r = s->query(sql(
        "SELECT id FROM jobs j WHERE task_count > 0 AND status IN ({queued}, {running}) AND NOT EXISTS "
        "(SELECT 1 FROM tasks t WHERE t.job_id = j.id AND t.status IN ({queued}, {running})) ORDER BY seq"));
    std::vector<std::string> out;
    for (std::size_t i = 0; i < r.size(); ++i) out.push_back(r.text(i, 0));
    return out;
}

// ---- external executors ----

std::vector<JobRecord> SqlStore::jobs_to_hand_over(const std::string& executor, const std::string& mark) {
    const auto s = m_port->reader();
    const SqlRows r =
        s->query(sql(std::string("SELECT ") + k_job_columns +
                     " FROM jobs WHERE executor = $1 AND (executor_ref IS NULL OR executor_ref = $2) "
                     "AND status = {queued} ORDER BY seq"),
                 {executor, mark});
    std::vector<JobRecord> out;
    for (std::size_t i = 0; i < r.size(); ++i) out.push_back(read_job(r, i, true));
    return out;
}

std::vector<JobRecord> SqlStore::unfinished_jobs_of(const std::string& executor) {
    const auto s = m_port->reader();
    const SqlRows r =
        s->query(sql(std::string("SELECT ") + k_job_columns +
                     " FROM jobs WHERE executor = $1 AND status IN ({queued}, {running}) ORDER BY seq"),
                 {executor});
    std::vector<JobRecord> out;
    for (std::size_t i = 0; i < r.size(); ++i) out.push_back(read_job(r, i, true));
    return out;
}

bool SqlStore::set_executor_ref(const std::string& id, const std::string& ref,
                                const std::optional<std::string>& expected) {
    const auto s = m_port->writer();
    if (!expected)
        return s->query("UPDATE jobs SET executor_ref = $1 WHERE id = $2 AND executor_ref IS NULL", {ref, id})
                   .affected > 0;
    return s->query("UPDATE jobs SET executor_ref = $1 WHERE id = $2 AND executor_ref = $3",
                    {ref, id, *expected})
               .affected > 0;
}

bool SqlStore::fail_unfinished(const std::string& id, const std::string& code, const std::string& message) {
    const auto s = m_port->writer();
    Tx tx(*s);
    if (s->query(
             sql("UPDATE jobs SET status = {failed}, finished_at = $1, error_code = $2, error_message = $3, "
                 "lease_expires_at = NULL WHERE id = $4 AND status IN ({queued}, {running})"),
             {now_ms(), code, message, id})
            .affected == 0)
        return false;
    close_run(*s, id, name_of(Status::failed));
    tx.commit();
    return true;
}

// ---- jobs: claim, lease, finish ----

std::optional<JobRecord> SqlStore::claim_next() {
    const auto s = m_port->writer();
    Tx tx(*s);
    // Jobs with tasks are never claimed whole: their tasks are (claim_task). {skip_locked}: a
    // row another host is claiming right now is passed over, not waited for, so N hosts claim N
    // different jobs in parallel.
    const SqlRows r = s->query(
        sql(std::string("UPDATE jobs SET status = {running}, started_at = $1, attempts = attempts + 1, "
                        "progress = 0, host_id = $2, lease_expires_at = {now} + $3 WHERE seq = (SELECT "
                        "seq FROM jobs WHERE status = {queued} AND task_count = 0 ORDER BY seq LIMIT 1"
                        "{skip_locked}) RETURNING ") +
            k_job_columns),
        {now_ms(), m_options.host_id, m_options.lease_ms});
    if (r.empty()) return std::nullopt;
    JobRecord rec = read_job(r, 0, true);
    s->query("INSERT INTO job_runs (job_id, attempt, started_at, host_id) VALUES ($1, $2, $3, $4)",
             {rec.id, rec.attempts, rec.started_at_ms, m_options.host_id});
    tx.commit();
    return rec;
}

std::vector<std::string> SqlStore::renew(const std::vector<HeldRun>& held) {
    std::vector<std::string> lost;
    if (held.empty()) return lost;
    const auto s = m_port->writer();
    Tx tx(*s);
    const std::string update =
        sql("UPDATE jobs SET lease_expires_at = {now} + $1 WHERE id = $2 AND attempts = $3 AND status = "
            "{running} AND host_id = $4");
    for (const auto& h : held)
        if (s->query(update, {m_options.lease_ms, h.id, h.attempt, m_options.host_id}).affected == 0)
            lost.push_back(h.id);
    tx.commit();
    return lost;
}

void SqlStore::set_progress(const std::string& id, int attempt, double progress) {
    // A safety net only (the runners report forward): what clients read never goes back within a
    // run and stays in [0, 1]; a non-finite report is dropped.
    if (!std::isfinite(progress)) return;
    progress = std::clamp(progress, 0.0, 1.0);
    const auto s = m_port->writer();
    s->query(
        sql("UPDATE jobs SET progress = {greatest}(progress, $1) WHERE id = $2 AND status = {running} AND "
            "attempts = $3"),
        {progress, id, attempt});
}

bool SqlStore::finish_succeeded(const std::string& id, int attempt, const json& result,
                                const std::optional<std::string>& trajectory,
                                const std::optional<std::string>& ga_trajectory) {
    // The job document never changes after submission, so it is read, and the result indexed,
    // outside the transition.
    json job;
    {
        const auto r = m_port->reader();
        const SqlRows j = r->query(sql("SELECT job FROM jobs WHERE id = $1 AND status = {running} AND "
                                       "attempts = $2"),
                                   {id, attempt});
        if (j.empty()) return false;
        job = json::parse(j.text(0, 0));
    }
    const std::string document = result.dump();
    const aga::api::ResultIndex index = aga::api::index_result(job, result);
    const long long now = now_ms();
    const auto s = m_port->writer();
    Tx tx(*s);
    // Fenced: still running this attempt (a concurrent cancel or expiry on another host holds
    // the row lock and is seen once it commits).
    if (s->query(
             sql("UPDATE jobs SET status = {succeeded}, progress = 1, finished_at = $1, lease_expires_at = "
                 "NULL WHERE id = $2 AND status = {running} AND attempts = $3"),
             {now, id, attempt})
            .affected == 0)
        return false;
    // A plain INSERT: a second result for the same job is a constraint error, never a silent
    // overwrite, which is the store's half of "run to completion exactly once".
    std::vector<SqlParam> params{id,
                                 job.at("type").get<std::string>(),
                                 job_name(job),
                                 index.body,
                                 now,
                                 document,
                                 summary_value(index),
                                 index.outcome};
    std::string names = "job_id, type, name, body, finished_at, document, summary, outcome";
    std::string values = "$1, $2, $3, $4, $5, $6, $7, $8";
    for (const auto& col : aga::api::indexed_result_columns()) {
        params.push_back(column_value(index, col.name));
        names += ", " + col.name;
        values += ", $" + std::to_string(params.size());
    }
    s->query("INSERT INTO results (" + names + ") VALUES (" + values + ")", params);
    if (trajectory)
        s->query(
            "INSERT INTO trajectories (job_id, encoding, points, data) VALUES ($1, 'aga-table-v1+zlib', 0, "
            "$2)",
            {id, SqlBlob{*trajectory}});
    if (ga_trajectory)
        s->query(
            "INSERT INTO pass_trajectories (job_id, pass, encoding, data) VALUES ($1, 'ga', "
            "'aga-table-v1+zlib', $2)",
            {id, SqlBlob{*ga_trajectory}});
    close_run(*s, id, name_of(Status::succeeded));
    tx.commit();
    return true;
}

bool SqlStore::finish_failed(const std::string& id, int attempt, const std::string& code,
                             const std::string& message) {
    // The error code "cancelled" (docs/api.md) ends the job cancelled, every other one failed.
    const Status status = code == name_of(Status::cancelled) ? Status::cancelled : Status::failed;
    const auto s = m_port->writer();
    Tx tx(*s);
    if (s->query(sql("UPDATE jobs SET status = $1, finished_at = $2, error_code = $3, error_message = $4, "
                     "lease_expires_at = NULL WHERE id = $5 AND status = {running} AND attempts = $6"),
                 {name_of(status), now_ms(), code, message, id, attempt})
            .affected == 0)
        return false;
    close_run(*s, id, name_of(status));
    tx.commit();
    return true;
}

bool SqlStore::requeue(const std::string& id, int attempt) {
    const auto s = m_port->writer();
    Tx tx(*s);
    if (s->query(
             sql("UPDATE jobs SET status = {queued}, progress = 0, started_at = NULL, attempts = attempts - "
                 "1, lease_expires_at = NULL WHERE id = $1 AND status = {running} AND attempts = $2"),
             {id, attempt})
            .affected == 0)
        return false;
    close_run(*s, id, "interrupted");
    tx.commit();
    return true;
}

CancelOutcome SqlStore::cancel(const std::string& id) {
    const auto s = m_port->writer();
    Tx tx(*s);
    const SqlRows r = s->query(sql("SELECT status FROM jobs WHERE id = $1{for_update}"), {id});
    if (r.empty()) return CancelOutcome::not_found;
    const Status status = stored_status(r.text(0, 0));
    if (status == Status::cancelled) return CancelOutcome::already_cancelled;
    if (is_finished(status)) return CancelOutcome::finished;
    s->query(sql("UPDATE jobs SET status = {cancelled}, finished_at = $1, error_code = $2, error_message = "
                 "'cancelled by request', lease_expires_at = NULL WHERE id = $3"),
             {now_ms(), name_of(Status::cancelled), id});
    close_run(*s, id, name_of(Status::cancelled));
    tx.commit();
    return CancelOutcome::cancelled;
}

bool SqlStore::purge(const std::string& id) {
    const auto s = m_port->writer();
    // The job's results, trajectories, runs and tasks go with it (ON DELETE CASCADE).
    return s->query("DELETE FROM jobs WHERE id = $1", {id}).affected > 0;
}

// ---- orphans: expired leases and start-up recovery ----

// Requeues (the attempt counted) or fails the running plain jobs of `scope`, each locked
// ({skip_locked}) so two hosts expiring at once never handle the same job twice.
std::pair<int, int> SqlStore::orphan_jobs(Scope scope, int max_attempts, const char* outcome,
                                          const char* reason) {
    const auto s = m_port->writer();
    Tx tx(*s);
    std::string select = "SELECT id, attempts FROM jobs WHERE status = {running} AND task_count = 0";
    std::vector<SqlParam> params;
    if (scope == Scope::expired) select += " AND lease_expires_at < {now}";
    if (scope == Scope::own_host) {
        select += " AND host_id = $1";
        params.push_back(m_options.host_id);
    }
    const SqlRows r = s->query(sql(select + "{skip_locked}"), params);
    int requeued = 0, failed = 0;
    for (std::size_t i = 0; i < r.size(); ++i) {
        const std::string id = r.text(i, 0);
        const int attempts = static_cast<int>(r.int64(i, 1));
        close_run(*s, id, outcome);
        if (attempts >= max_attempts) {
            s->query(sql("UPDATE jobs SET status = {failed}, finished_at = $1, error_code = 'max_attempts', "
                         "error_message = $2, lease_expires_at = NULL WHERE id = $3"),
                     {now_ms(),
                      "the host running it stopped or lost the store during each of the " +
                          std::to_string(attempts) + " runs of this job",
                      id});
            ++failed;
            log_event("job.failed", {{"id", id}, {"reason", "max_attempts"}, {"attempts", attempts}});
        } else {
            s->query(
                sql("UPDATE jobs SET status = {queued}, progress = 0, started_at = NULL, lease_expires_at = "
                    "NULL WHERE id = $1"),
                {id});
            ++requeued;
            log_event("job.requeued", {{"id", id}, {"reason", reason}, {"attempts", attempts}});
        }
    }
    tx.commit();
    return {requeued, failed};
}

// Tasks of `scope` among the running ones go back to the queue with their attempt counted, or
// fail once started max_attempts times; their job stays as it was (a sweep killed mid-run
// resumes with its unfinished cases only; finished ones are never re-run). Only task rows are
// locked here ({skip_locked}: a task being finished is left alone); the jobs' progress is
// refreshed in a transaction of its own afterwards, so this never waits on a job row that a
// finish_task holds while it waits on a task.
std::pair<int, int> SqlStore::orphan_tasks(Scope scope, int max_attempts, const char* reason) {
    // The running tasks of `scope`, numbering the host's id (Scope::own_host) `$host`.
    const auto in_scope = [&](const std::string& host) {
        std::string where = "status = {running}";
        if (scope == Scope::expired) where += " AND lease_expires_at < {now}";
        if (scope == Scope::own_host) where += " AND host_id = " + host;
        return where;
    };
    const bool by_host = scope == Scope::own_host;
    int requeued = 0, failed = 0;
    {
        const auto s = m_port->writer();
        Tx tx(*s);
        std::vector<SqlParam> params{now_ms(), max_attempts};
        if (by_host) params.push_back(m_options.host_id);
        failed = static_cast<int>(
            s->query(
                 sql("UPDATE tasks SET status = {failed}, finished_at = $1, lease_expires_at = NULL, error = "
                     "'the host running it stopped or lost the store during each of the ' || attempt || ' "
                     "runs of this case' WHERE (job_id, idx) IN (SELECT job_id, idx FROM tasks WHERE " +
                     in_scope("$3") + " AND attempt >= $2{skip_locked})"),
                 params)
                .affected);
        std::vector<SqlParam> host;
        if (by_host) host.push_back(m_options.host_id);
        requeued = static_cast<int>(
            s->query(
                 sql("UPDATE tasks SET status = {queued}, started_at = NULL, lease_expires_at = NULL WHERE "
                     "(job_id, idx) IN (SELECT job_id, idx FROM tasks WHERE " +
                     in_scope("$1") + "{skip_locked})"),
                 host)
                .affected);
        tx.commit();
    }
    if (requeued) log_event("task.requeued", {{"reason", reason}, {"tasks", requeued}});
    if (failed) {
        log_event("task.failed", {{"reason", "max_attempts"}, {"tasks", failed}});
        const auto s = m_port->writer();
        s->query(
            sql("UPDATE jobs SET progress = {greatest}(progress, (SELECT CAST(COUNT(*) AS DOUBLE PRECISION) "
                "FROM tasks t WHERE t.job_id = jobs.id AND t.status IN ({succeeded}, {failed})) / "
                "task_count) WHERE task_count > 0 AND status IN ({queued}, {running})"));
    }
    return {requeued, failed};
}

std::pair<int, int> SqlStore::expire_leases(int max_attempts) {
    return orphan_jobs(Scope::expired, max_attempts, "lease_expired", "lease_expired");
}

std::pair<int, int> SqlStore::expire_task_leases(int max_attempts) {
    return orphan_tasks(Scope::expired, max_attempts, "lease_expired");
}

std::pair<int, int> SqlStore::recover(int max_attempts) {
    if (!m_port->shared_by_hosts()) {
        // One host owns the store, so every job running at start-up is an orphan.
        const auto jobs = orphan_jobs(Scope::all, max_attempts, "crashed", "recovery");
        orphan_tasks(Scope::all, max_attempts, "recovery");
        return jobs;
    }
    // Runs held under this host id are from an earlier life of this host (a fixed --host-id
    // restarted after a crash): nobody renews them. Other hosts' runs are theirs until their
    // leases expire.
    const auto own = orphan_jobs(Scope::own_host, max_attempts, "crashed", "recovery");
    const auto expired = expire_leases(max_attempts);
    orphan_tasks(Scope::own_host, max_attempts, "recovery");
    expire_task_leases(max_attempts);
    return {own.first + expired.first, own.second + expired.second};
}

// ---- tasks: claim, lease, finish ----

std::optional<TaskRecord> SqlStore::claim_task(const std::optional<std::string>& job_id) {
    // A task's claim locks the task's row and then (at its job's first case) the job's; a task's
    // finish the job's row and then the task's: concurrent claims and finishes of one job can
    // deadlock on PostgreSQL, which aborts one of them whole, so it is run again.
    return retry_on(SqlError::Kind::conflict, 8, [&]() -> std::optional<TaskRecord> {
        const auto s = m_port->writer();
        Tx tx(*s, true);
        const long long now = now_ms();
        // {skip_locked} as for jobs: hosts claim different cases in parallel.
        std::vector<SqlParam> params{now, m_options.host_id, m_options.lease_ms};
        if (job_id) params.push_back(*job_id);
        const SqlRows r = s->query(
            sql("UPDATE tasks SET status = {running}, attempt = attempt + 1, started_at = $1, host_id = $2, "
                "lease_expires_at = {now} + $3 WHERE (job_id, idx) = (SELECT t.job_id, t.idx FROM tasks t "
                "JOIN "
                "jobs j ON j.id = t.job_id WHERE t.status = {queued} AND j.status IN ({queued}, {running}) " +
                std::string(job_id ? "AND j.id = $4 " : "AND j.executor IS NULL ") +
                "ORDER "
                "BY j.seq, t.idx LIMIT 1{skip_locked_t}) RETURNING job_id, idx, attempt, spec, (SELECT type "
                "FROM "
                "jobs WHERE jobs.id = tasks.job_id), (SELECT status FROM jobs WHERE jobs.id = tasks.job_id)"),
            params);
        if (r.empty()) return std::nullopt;
        TaskRecord rec;
        rec.job_id = r.text(0, 0);
        rec.index = static_cast<int>(r.int64(0, 1));
        rec.attempt = static_cast<int>(r.int64(0, 2));
        rec.task = json::parse(r.text(0, 3));
        rec.job_type = r.text(0, 4);
        // The job runs from its first case on (attempt 1, one run row). A second host's first
        // case waits for the job's row lock here and then finds it running.
        if (stored_status(r.text(0, 5)) == Status::queued) {
            const SqlRows j =
                s->query(sql("UPDATE jobs SET status = {running}, started_at = $1, attempts = "
                             "attempts + 1 WHERE id = $2 AND status = {queued} RETURNING attempts"),
                         {now, rec.job_id});
            if (!j.empty())
                s->query(
                    "INSERT INTO job_runs (job_id, attempt, started_at, host_id) VALUES ($1, $2, $3, $4)",
                    {rec.job_id, j.int64(0, 0), now, m_options.host_id});
        }
        tx.commit();
        return rec;
    });
}

std::optional<std::variant<JobRecord, TaskRecord>> SqlStore::claim_work() {
    std::optional<long long> job_seq, task_seq;
    {
        const auto s = m_port->reader();
        const SqlRows r = s->query(sql(
            "SELECT (SELECT seq FROM jobs WHERE status = {queued} AND task_count = 0 ORDER BY seq LIMIT 1), "
            "(SELECT j.seq FROM tasks t JOIN jobs j ON j.id = t.job_id WHERE t.status = {queued} AND "
            "j.status IN ({queued}, {running}) AND j.executor IS NULL ORDER BY j.seq LIMIT 1)"));
        job_seq = r.opt_int64(0, 0);
        task_seq = r.opt_int64(0, 1);
    }
    if (!job_seq && !task_seq) return std::nullopt;
    // Another worker or host may take the chosen one in between; the claim then returns the next
    // or none.
    if (task_seq && (!job_seq || *task_seq < *job_seq)) {
        if (auto t = claim_task()) return std::variant<JobRecord, TaskRecord>(std::move(*t));
    }
    if (auto j = claim_next()) return std::variant<JobRecord, TaskRecord>(std::move(*j));
    if (auto t = claim_task()) return std::variant<JobRecord, TaskRecord>(std::move(*t));
    return std::nullopt;
}

TaskFinish SqlStore::finish_task(const std::string& job_id, int index, int attempt, bool succeeded,
                                 const std::string& result_or_error) {
    return retry_on(SqlError::Kind::conflict, 8, [&] {
        const auto s = m_port->writer();
        Tx tx(*s, true);
        // The job's row first: the finishes of one job's cases are serialised, so exactly one of
        // them counts no case left and returns `last` (READ COMMITTED alone would let two
        // concurrent last finishes each see the other's case still running).
        if (s->query(sql("SELECT 1 FROM jobs WHERE id = $1 AND status = {running}{for_update}"), {job_id})
                .empty())
            return TaskFinish::stale;
        // Fenced by attempt: a host whose lease was taken over finds another attempt (or queued).
        // The statement starts after the job's lock above, so what it counts holds every other
        // finish of this job that committed first.
        const SqlRows n = s->query(
            sql("UPDATE tasks SET status = $1, finished_at = $2, result = $3, error = $4, lease_expires_at = "
                "NULL "
                "WHERE job_id = $5 AND idx = $6 AND status = {running} AND attempt = $7 RETURNING (SELECT "
                "COUNT(*) FROM tasks o WHERE o.job_id = $5 AND o.idx <> $6 AND o.status IN ({queued}, "
                "{running}))"),
            {name_of(succeeded ? Status::succeeded : Status::failed), now_ms(),
             succeeded ? SqlParam(result_or_error) : SqlParam(std::nullopt),
             succeeded ? SqlParam(std::nullopt) : SqlParam(result_or_error), job_id, index, attempt});
        if (n.empty()) return TaskFinish::stale;
        const long long unfinished = n.int64(0, 0);
        s->query(
            sql("UPDATE jobs SET progress = {greatest}(progress, CAST(task_count - $1 AS DOUBLE PRECISION) / "
                "task_count) WHERE id = $2 AND task_count > 0"),
            {unfinished, job_id});
        tx.commit();
        return unfinished == 0 ? TaskFinish::last : TaskFinish::more;
    });
}

bool SqlStore::requeue_task(const std::string& job_id, int index, int attempt) {
    const auto s = m_port->writer();
    Tx tx(*s, true);
    const bool done =
        s->query(sql("UPDATE tasks SET status = {queued}, attempt = attempt - 1, started_at = NULL, "
                     "lease_expires_at = NULL WHERE job_id = $1 AND idx = $2 AND status = {running} AND "
                     "attempt = "
                     "$3"),
                 {job_id, index, attempt})
            .affected > 0;
    tx.commit();
    return done;
}

std::vector<HeldTask> SqlStore::renew_tasks(const std::vector<HeldTask>& held) {
    std::vector<HeldTask> lost;
    if (held.empty()) return lost;
    const auto s = m_port->writer();
    Tx tx(*s, true);  // a lost renewal only shortens the lease
    // Still this attempt, here, and its job not cancelled or purged.
    const std::string update = sql(
        "UPDATE tasks SET lease_expires_at = {now} + $1 WHERE job_id = $2 AND idx = $3 AND attempt = $4 AND "
        "status = {running} AND host_id = $5 AND EXISTS (SELECT 1 FROM jobs j WHERE j.id = tasks.job_id AND "
        "j.status = {running})");
    for (const auto& h : held)
        if (s->query(update, {m_options.lease_ms, h.job_id, h.index, h.attempt, m_options.host_id})
                .affected == 0)
            lost.push_back(h);
    tx.commit();
    return lost;
}

}  // namespace aga::server
