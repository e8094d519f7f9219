// The JSON reader of 2D transfer functions (TransferFunction2D.h), called by
// TransferFunction::fromJsonText for a document with "widgets" or "classes".
#pragma once

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "slitview/renderer/TransferFunction2D.h"

namespace slitview {

// Throws InputError naming `where` and the field.
std::shared_ptr<const TransferFunction2D> transferFunction2DFromJson(const nlohmann::json& j, const std::string& where);

}  // namespace slitview
