#include "aga/aero/lazy_database.hpp"

#include <stdexcept>

namespace aga::aero {

LazyAeroDatabase::LazyAeroDatabase(AeroDatabase full) : m_db(std::move(full)) {
    m_db.check();
    m_cells = m_db.alpha_rad.size() * m_db.x.size();
    m_ready = std::make_unique<std::atomic<bool>[]>(m_cells);
    for (std::size_t k = 0; k < m_cells; ++k) m_ready[k].store(true, std::memory_order_relaxed);
    m_complete.store(true, std::memory_order_release);
}

LazyAeroDatabase::LazyAeroDatabase(AeroDatabase grid, CellFunction cell)
    : m_db(std::move(grid)), m_cell(std::move(cell)) {
    if (!m_cell) throw std::invalid_argument("LazyAeroDatabase: no cell function");
    m_cells = m_db.alpha_rad.size() * m_db.x.size();
    m_db.cl.assign(m_cells, 0.0);
    m_db.cd.assign(m_cells, 0.0);
    m_db.cs.assign(m_cells, 0.0);
    m_db.check();
    m_ready = std::make_unique<std::atomic<bool>[]>(m_cells);
    for (std::size_t k = 0; k < m_cells; ++k) m_ready[k].store(false, std::memory_order_relaxed);
}

void LazyAeroDatabase::fill(std::size_t k) const {
    std::lock_guard lock(m_mutex);
    if (m_ready[k].load(std::memory_order_relaxed)) return;
    const std::size_t nx = m_db.x.size();
    const AeroCoefficients c = m_cell(m_db.alpha_rad[k / nx], m_db.x[k % nx]);
    m_db.cl[k] = c.cl;
    m_db.cd[k] = c.cd;
    m_db.cs[k] = c.cs;
    m_ready[k].store(true, std::memory_order_release);
}

const AeroDatabase& LazyAeroDatabase::complete(const std::function<void(double)>& progress) const {
    if (!m_complete.load(std::memory_order_acquire)) {
        const std::size_t nx = m_db.x.size(), na = m_db.alpha_rad.size();
        for (std::size_t i = 0; i < na; ++i) {
            for (std::size_t j = 0; j < nx; ++j) ensure(i * nx + j);
            if (progress) progress(static_cast<double>(i + 1) / static_cast<double>(na));
        }
        m_complete.store(true, std::memory_order_release);
    }
    return m_db;
}

std::size_t LazyAeroDatabase::cells_computed() const {
    std::size_t n = 0;
    for (std::size_t k = 0; k < m_cells; ++k) n += m_ready[k].load(std::memory_order_acquire) ? 1 : 0;
    return n;
}

}  // namespace aga::aero
