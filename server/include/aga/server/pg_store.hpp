#pragma once
// PgStore, the job store several agad hosts share (declared with the state machine it runs).
#include "aga/server/sql_store.hpp"
