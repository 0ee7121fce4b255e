// Pinocchio's models from their text serialisation: Boost.Serialization's archives, alone in this
// translation unit because they cost a third of the tick's compile time (see tick.hpp).
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>

#include "tick.hpp"

namespace lgrhp_tick {

void load_model(pinocchio::Model& model, const char* text) { model.loadFromString(text); }

}  // namespace lgrhp_tick
