#pragma once
// The seed's aerodynamic chain for a waverider (Sections 4.3-4.4): a continuum database from the
// modified Newtonian method over (alpha, Mach), a free-molecular database from Schaaf-Chambre (or
// imported DSMC results) over (alpha, speed ratio), and at run time the bridging of Eqs.
// (4.13)-(4.14) on the Knudsen number (4.1) formed with the local mean free path and the vehicle
// length.

#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "aga/aero/database.hpp"
#include "aga/aero/lazy_database.hpp"
#include "aga/aero/mesh.hpp"
#include "aga/aero/panel_methods.hpp"
#include "aga/aero/waverider.hpp"
#include "aga/aerodynamics.hpp"

namespace aga::aero {

struct DatabaseGrids {
    std::vector<double> alpha_deg;    // ascending
    std::vector<double> mach;         // continuum, ascending; the highest is where max L/D is quoted
    std::vector<double> speed_ratio;  // free molecular, ascending
};
// 41 angles (-10..30 deg), 20 Mach numbers (1.5..40), 15 speed ratios (1..50: Jupiter passes reach
// s ~ 47, Mars ~ 38).
DatabaseGrids default_grids();

struct WaveriderSettings {
    WaveriderParameters geometry;
    WaveriderMeshOptions mesh;
    DatabaseGrids grids = default_grids();
    NewtonianSettings continuum;
    FreeMolecularSettings free_molecular;
    double bridging_log10_offset = 2.0;  // c of Eq. (4.13)
};

AeroDatabase make_continuum_database(const std::vector<Panel>& panels, double reference_area_m2,
                                     const std::vector<double>& alpha_deg, const std::vector<double>& mach,
                                     const NewtonianSettings& settings,
                                     const std::function<void(double)>& progress = {});
AeroDatabase make_free_molecular_database(const std::vector<Panel>& panels, double reference_area_m2,
                                          const std::vector<double>& alpha_deg,
                                          const std::vector<double>& speed_ratio,
                                          const FreeMolecularSettings& settings,
                                          const std::function<void(double)>& progress = {});

// Speed ratio of the flow (Eq. 4.12): V / sqrt(2 R T) when temperature and gas constant are known,
// else M sqrt(gamma / 2); NaN when neither is.
double flow_speed_ratio(const FlowConditions& flow);
// Mach of the flow: flow.mach, else V / sqrt(gamma R T); NaN when unknown.
double flow_mach(const FlowConditions& flow);

class WaveriderAerodynamics : public AerodynamicModel {
public:
    struct Properties {
        double reference_area_m2 = 0.0;  // Eq. (4.5) (or the imported mesh's given value)
        double volume_m3 = 0.0;          // of the mesh
        double length_m = 0.0;           // Kn's characteristic length
        std::size_t panels = 0;
        // Continuum, at the highest Mach of the grid, refined on the panel method itself.
        double max_lift_to_drag = 0.0;
        double alpha_at_max_lift_to_drag_rad = 0.0;
        double cl_at_max_lift_to_drag = 0.0;
        double cd_at_max_lift_to_drag = 0.0;
    };
    // Everything a run-time evaluation knows, for diagnostics and tests.
    struct Evaluation {
        AeroCoefficients coefficients;
        double knudsen = 0.0;
        double bridging = 0.0;  // F of Eq. (4.13): 0 continuum, 1 free molecular
        bool continuum_clamped = false;
        bool free_molecular_clamped = false;
    };

    WaveriderAerodynamics(AeroDatabase continuum, AeroDatabase free_molecular, Properties properties,
                          double bridging_log10_offset, std::string name);
    // Tables filled on demand (build_mesh_aerodynamics: only the cells a run reads are computed).
    using Table = std::shared_ptr<const LazyAeroDatabase>;
    WaveriderAerodynamics(Table continuum, Table free_molecular, Properties properties,
                          double bridging_log10_offset, std::string name);

    // The continuum table is read at the flow's Mach, the free-molecular one at its speed ratio
    // (Eq. 4.12) or, for a table over velocity_mps, at the airspeed.
    Evaluation evaluate(double alpha_rad, double beta_rad, const FlowConditions& flow) const;
    // Sideslip is not tabulated (the seed's databases are at beta = 0), so beta does not enter.
    AeroCoefficients coefficients(double alpha_rad, double beta_rad,
                                  const FlowConditions& flow) const override;
    std::optional<double> alpha_at_max_lift_to_drag_rad() const override {
        return m_properties.alpha_at_max_lift_to_drag_rad;
    }
    std::string name() const override { return m_name; }

    // The whole tables (every cell computed on the first call: ~75 ms for the default grids).
    const AeroDatabase& continuum() const { return m_continuum->complete(); }
    const AeroDatabase& free_molecular() const { return m_free_molecular->complete(); }
    // The tables as filled so far (cells_computed() says how much of them a run needed).
    const Table& continuum_table() const { return m_continuum; }
    const Table& free_molecular_table() const { return m_free_molecular; }
    const Properties& properties() const { return m_properties; }
    // Computes every cell of both tables (what continuum() and free_molecular() do), reporting
    // the fraction done to `progress`, which may throw to abort.
    void complete_tables(const std::function<void(double)>& progress = {}) const;

private:
    Table m_continuum;
    Table m_free_molecular;
    Properties m_properties;
    double m_bridging_offset;
    double m_knudsen_low, m_knudsen_high;  // where F of Eq. (4.13) reaches 0 and 1
    std::string m_name;
};

using WaveriderAerodynamicsPtr = std::shared_ptr<const WaveriderAerodynamics>;

// Refines the continuum maximum of L/D on the panel method (golden section around the best grid
// angle) at the given Mach.
MaxLiftToDrag refine_max_lift_to_drag(const std::vector<Panel>& panels, double reference_area_m2,
                                      const AeroDatabase& continuum, double mach,
                                      const NewtonianSettings& settings);
// The same from the grid's maximum `coarse` (max_lift_to_drag on the table) over `alpha_rad`.
MaxLiftToDrag refine_max_lift_to_drag(const std::vector<Panel>& panels, double reference_area_m2,
                                      const std::vector<double>& alpha_rad, const MaxLiftToDrag& coarse,
                                      double mach, const NewtonianSettings& settings);

// Builds the mesh and the properties (the maximum L/D reads two columns of the continuum table);
// the databases' other cells are computed when a look-up first reads them (LazyAeroDatabase).
// `progress` receives the fraction done and may throw to abort (the job layer's cancellation).
WaveriderAerodynamicsPtr build_waverider_aerodynamics(const WaveriderSettings& settings,
                                                      const std::function<void(double)>& progress = {});
// The same chain for any closed mesh in the body frame (e.g. an imported STL or SPARTA surface):
// the reference area and the Knudsen length are given, settings.geometry is not used. Triangles
// tagged SurfacePart::base receive Eq. (4.16).
WaveriderAerodynamicsPtr build_mesh_aerodynamics(const TriangleMesh& mesh, double reference_area_m2,
                                                 double length_m, const WaveriderSettings& settings,
                                                 const std::string& name,
                                                 const std::function<void(double)>& progress = {});
// Assembles a model from given databases (e.g. read from CSV files or from DSMC), taking the
// maximum L/D from the continuum database at its highest flow value.
WaveriderAerodynamicsPtr assemble_aerodynamics(AeroDatabase continuum, AeroDatabase free_molecular,
                                               WaveriderAerodynamics::Properties properties,
                                               double bridging_log10_offset, const std::string& name);
// The same on tables that may fill on demand (one regime from a file, the other computed).
WaveriderAerodynamicsPtr assemble_aerodynamics(WaveriderAerodynamics::Table continuum,
                                               WaveriderAerodynamics::Table free_molecular,
                                               WaveriderAerodynamics::Properties properties,
                                               double bridging_log10_offset, const std::string& name);

// A bounded, thread-safe cache of built models keyed by every setting that changes the result,
// so that a simulation naming the same waverider as an earlier aerodb job does not recompute it.
class WaveriderCache {
public:
    explicit WaveriderCache(std::size_t capacity = 16) : m_capacity(capacity > 0 ? capacity : 1) {}
    WaveriderAerodynamicsPtr get_or_build(const WaveriderSettings& settings,
                                          const std::function<void(double)>& progress = {});
    // Any model under a caller-made key (which must capture every input of `build`).
    WaveriderAerodynamicsPtr get_or_build(const std::string& key,
                                          const std::function<WaveriderAerodynamicsPtr()>& build);
    bool contains(const std::string& key) const;
    std::size_t size() const;
    std::size_t builds() const;  // how many times a model was actually computed
    void clear();
    static std::string key(const WaveriderSettings& settings);

private:
    std::size_t m_capacity;
    mutable std::mutex m_mutex;
    std::map<std::string, WaveriderAerodynamicsPtr> m_models;
    std::vector<std::string> m_order;  // insertion order, oldest first
    std::size_t m_builds = 0;
};

// The factory the simulator uses: with a cache, the same settings return the same model.
AerodynamicModelPtr make_waverider_aerodynamics(const WaveriderSettings& settings,
                                                WaveriderCache* cache = nullptr);

}  // namespace aga::aero
