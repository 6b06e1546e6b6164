#pragma once
// An aerodynamic database whose cells are computed on the first look-up that reads them, so that
// nothing is built until a job needs it. A waverider's tables cost one panel integration per cell
// (41 x 20 Newtonian and 41 x 15 Schaaf-Chambre cells over 3,840 panels by default, ~75 ms), while
// a pass at a fixed angle of attack reads two rows of each, and the maximum L/D of the properties
// two columns of the continuum one. Every cell holds exactly the value a table filled up front
// would hold (the same function on the same grid point), so results do not depend on which cells
// were read first; complete() fills the rest when a caller needs the whole table (the aerodb job,
// CSV).
//
// Thread-safe: look-ups may run on several threads (sweeps, islands) on one shared model. A cell
// is computed under a mutex and published with a release store of its flag; a reader that sees
// the flag set (acquire) reads the value without locking.

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <mutex>

#include "aga/aero/database.hpp"

namespace aga::aero {

class LazyAeroDatabase {
public:
    // C_L, C_D, C_S at (alpha [rad], flow value) -- a grid point of the table.
    using CellFunction = std::function<AeroCoefficients(double alpha_rad, double x_value)>;

    // A table with every value given (nothing is computed).
    explicit LazyAeroDatabase(AeroDatabase full);
    // `grid` gives the axes and metadata (its coefficient arrays are replaced); `cell` computes
    // a value when it is first read. Throws std::invalid_argument when the grid is not ascending.
    LazyAeroDatabase(AeroDatabase grid, CellFunction cell);
    LazyAeroDatabase(const LazyAeroDatabase&) = delete;
    LazyAeroDatabase& operator=(const LazyAeroDatabase&) = delete;

    // AeroDatabase::lookup, filling the (at most four) cells it reads first.
    AeroLookup lookup(double alpha_rad, double x_value) const {
        const AeroStencil s = m_db.stencil(alpha_rad, x_value);
        ensure(s.k00);
        ensure(s.k01);
        ensure(s.k10);
        ensure(s.k11);
        return m_db.interpolate(s);
    }
    // The grids and metadata; the coefficient arrays hold only the cells computed so far.
    const AeroDatabase& grid() const { return m_db; }
    // Every cell computed; the table is complete from then on. `progress` receives the fraction
    // done after each row and may throw to abort (the cells computed so far stay).
    const AeroDatabase& complete(const std::function<void(double)>& progress = {}) const;
    std::size_t cells() const { return m_cells; }
    std::size_t cells_computed() const;

private:
    void ensure(std::size_t k) const {
        if (!m_ready[k].load(std::memory_order_acquire)) fill(k);
    }
    void fill(std::size_t k) const;  // computes cell k under the lock unless another thread did

    mutable AeroDatabase m_db;
    CellFunction m_cell;
    std::size_t m_cells = 0;
    std::unique_ptr<std::atomic<bool>[]> m_ready;
    mutable std::atomic<bool> m_complete{false};
    mutable std::mutex m_mutex;
};

}  // namespace aga::aero
