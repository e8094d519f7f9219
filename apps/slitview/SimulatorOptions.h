// What `slitview simulate` and `slitview check-tearing` share (defined in
// CmdSimulate.cpp): the input and tearing options, the eye, the report's
// input record, warnings.
#pragma once

#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>

#include "slitview/simulator/Inputs.h"
#include "slitview/simulator/Tearing.h"

namespace slitview::app {

void addSimulatorInputOptions(CLI::App& cmd, simulator::InputSpec& spec);
// Refuses input and tearing options that the input given does not use
// (--quilt-views without --quilt, --model with frames, --ideal-threshold
// without --ideal); `given` is givenOptions of the command.
void refuseUnusedInputOptions(const std::set<std::string>& given, const simulator::InputSpec& spec, bool ideal);
nlohmann::json simulatorInputJson(const simulator::LoadedInput& in);
// --eye X,Y,Z, or the display's design eye when empty; SettingsError for an
// eye at or behind the shutter.
glm::dvec3 parseEyeOption(const std::string& text, const multiview::DisplayGeometry& g);
void printWarnings(const std::vector<std::string>& warnings);
void addTearingOptions(CLI::App& cmd, simulator::TearingOptions& o);
void checkTearingOptions(const simulator::TearingOptions& o);
// --pupil MM (0 = a point eye); SettingsError outside [0, 50].
void addPupilOption(CLI::App& cmd, double& pupilMm);
void checkPupilOption(double pupilMm);
// --ipd (0 or positive) and --sweep (0 or positive); SettingsError otherwise.
void checkEyeSetOptions(double ipdMm, int sweep);

// The input loaded (its warnings printed) and the eye at --eye checked.
struct SimulatorInput {
  simulator::LoadedInput in;
  glm::dvec3 centre{0.0};
};
SimulatorInput loadSimulatorInput(const simulator::InputSpec& spec, const std::string& eye);

}  // namespace slitview::app
