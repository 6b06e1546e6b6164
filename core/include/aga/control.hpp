#pragma once
// Control of the pass: the simulator asks a Controller for the bank angle, angle of attack and
// sideslip once per guidance interval and holds them constant in between (Section 6.2).

#include <memory>

#include "aga/aerodynamics.hpp"
#include "aga/flight_parameters.hpp"

namespace aga {

struct ControlCommand {
    double bank_rad = 0.0;   // sigma of Eq. (2.8); 0 = lift up, positive = lift to the right
    double alpha_rad = 0.0;  // angle of attack, Eq. (2.9)
    double beta_rad = 0.0;   // sideslip
};

// What a guidance law may look at when it is asked for a command.
struct GuidanceInput {
    double time_s = 0.0;                   // since the start of the simulation
    State state;                           // planetocentric inertial
    FlightParameters flight;               // relative to the rotating atmosphere
    double atmospheric_bending_rad = 0.0;  // Eq. (7.1), angle between the first and current position
    double density_kg_m3 = 0.0;
    double lift_acc_mps2 = 0.0;  // L of Eq. (2.11) with the previous command
    double drag_acc_mps2 = 0.0;  // D of Eq. (2.12) with the previous command
    // Convective + radiative stagnation-point heat flux with the previous command (the figure the
    // pass summary's peak and heat load are taken of).
    double heat_flux_w_m2 = 0.0;
    FlowConditions flow;  // free stream at the vehicle (airspeed 0 above the atmosphere)
    ControlCommand previous;
};

class Controller {
public:
    virtual ~Controller() = default;
    // Called at t = 0 and then at every guidance interval; may keep state between calls.
    virtual ControlCommand command(const GuidanceInput& in) = 0;
    // True when every command is the same whatever the input: the simulator may then take free
    // steps across guidance instants (IntegratorSettings::steps), since holding the command over
    // an instant changes nothing.
    virtual bool constant() const { return false; }
    // False when command() reads neither GuidanceInput::flight nor GuidanceInput::flow: the
    // simulator then leaves them at their defaults and saves their trigonometry on every instant.
    virtual bool reads_flight_state() const { return true; }
};

class ConstantController final : public Controller {
public:
    explicit ConstantController(ControlCommand c) : m_command(c) {}
    ControlCommand command(const GuidanceInput&) override { return m_command; }
    bool constant() const override { return true; }
    bool reads_flight_state() const override { return false; }

private:
    ControlCommand m_command;
};

}  // namespace aga
