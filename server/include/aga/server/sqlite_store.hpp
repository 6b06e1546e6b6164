#pragma once
// SqliteStore, the embedded single-host job store (declared with the state machine it runs).
#include "aga/server/sql_store.hpp"
