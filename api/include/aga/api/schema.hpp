#pragma once
// JSON Schema (2020-12) of every job type's document, generated from the readers that validate
// (one source of truth, docs/api.md "JSON Schemas"): while a seed spec is validated, every
// Reader call (spec_reader.hpp) notes the key it read, the type and the range or choices it
// checked, whether the key was required, its default and which keys the object allows. The notes
// of all seeds (the shipped examples/ plus api/schema_seeds/, compiled in) fold into one schema
// per type. What a reader checks by hand (a body's name, cross-field rules such as an inverted
// interval) is not in the schema, which is therefore never stricter than the daemon on what the
// seeds exercise; tests/api/test_schemas.py checks both agree on the examples and the bad cases.

#include <string>
#include <vector>

#include "aga/api/job.hpp"

namespace aga::api {

// What the Readers of one or more validations checked, by object path ("spec.vehicle",
// array elements as "spec.cases[]"); a validation records into it through
// ValidationContext::schema_trace.
class SchemaTrace;

// The job document schema of `type` ({"type", "name", "spec"}), built from `seed_jobs` (whole
// job documents; those of other types are ignored, those the reader rejects are skipped).
json build_job_schema(const std::string& type, const std::vector<json>& seed_jobs);

// The schemas served at /v1/schemas/{type}: built once from the compiled-in seeds. Null for an
// unknown type. The "$id" is /v1/schemas/{type}.
const json* job_schema(const std::string& type);
// {"schemas": [{"type", "description", "href", "seeds"}]} for /v1/schemas.
json job_schema_index();
// The top-level shape of a type's result document (summary and spec objects).
json result_schema(const std::string& type);

// The compiled-in seed jobs (examples/*.json and api/schema_seeds/*.json), by file name.
const std::vector<std::pair<std::string, json>>& schema_seed_jobs();

}  // namespace aga::api
