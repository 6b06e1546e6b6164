#pragma once
// The lock that keeps a SQLite store to one process (agad, or `aga task` without agad).
#include <unistd.h>

#include <string>

namespace aga::server {

// An exclusive lock for the daemon's lifetime on the database file itself and on DB.lock beside
// the file it names (every symbolic link resolved): a second agad on the same database, however
// it names the file (a symbolic link, a hard link, another path), would take the first one's
// running jobs for crashed ones and run them again. The kernel drops the locks when the process
// dies, kill -9 included, so a restart is never blocked.
class DatabaseLock {
public:
    // A PostgreSQL store is shared by design (leases keep hosts apart): no lock then.
    explicit DatabaseLock(const std::string& db_path);  // service.cpp
    ~DatabaseLock() {
        if (m_fd >= 0) ::close(m_fd);
        if (m_db_fd >= 0) ::close(m_db_fd);
    }
    DatabaseLock(const DatabaseLock&) = delete;
    DatabaseLock& operator=(const DatabaseLock&) = delete;

private:
    int m_fd = -1;     // DB.lock
    int m_db_fd = -1;  // the database file: open until the store has closed it (declared before it)
};

}  // namespace aga::server
