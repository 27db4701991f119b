// aldmp._core.wire: the words of the wire contract (aldmp/wire_names.hpp) for the Python
// client, so that it names the channels, states and actions as aldmpd and the CLI do.
#include <nanobind/stl/string.h>

#include <array>
#include <cstddef>
#include <string>
#include <string_view>

#include "aldmp/wire_names.hpp"
#include "bindings.hpp"

namespace aldmp::python {

namespace {

template <std::size_t N>
nb::tuple names(const std::array<std::string_view, N>& values) {
  nb::list list;
  for (const std::string_view value : values) list.append(std::string(value));
  return nb::tuple(list);
}

}  // namespace

void bind_wire(nb::module_& m) {
  nb::module_ wire = m.def_submodule(
      "wire", "The words of the wire contract (lcmtypes/*.lcm): channels, states, actions.");
  nb::dict channels;
  channels["setpoint"] = std::string(wire::kSetpointChannel);
  channels["status"] = std::string(wire::kStatusChannel);
  channels["target"] = std::string(wire::kTargetChannel);
  channels["phase"] = std::string(wire::kPhaseChannel);
  channels["robot_state"] = std::string(wire::kRobotStateChannel);
  channels["pose_setpoint"] = std::string(wire::kPoseSetpointChannel);
  channels["pose_target"] = std::string(wire::kPoseTargetChannel);
  wire.attr("CHANNELS") = channels;
  // By the numbers of lcmt_setpoint.state, lcmt_target_command.action and
  // lcmt_phase_command.action; "" at 0 of the actions: no action.
  wire.attr("STATE_NAMES") = names(wire::kStateNames);
  wire.attr("TARGET_ACTIONS") = names(wire::kTargetActions);
  wire.attr("PHASE_ACTIONS") = names(wire::kPhaseActions);
  wire.attr("COMMAND_NAMES") = names(wire::kCommandNames);
}

}  // namespace aldmp::python
