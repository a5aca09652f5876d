// Pinocchio's model, data and their serialization, for every Pinocchio the package allows:
// Pinocchio 4 gathers them in <pinocchio/multibody.hpp> and <pinocchio/serialization.hpp>,
// Pinocchio 3 has them only one header each.
#pragma once

#if __has_include(<pinocchio/multibody.hpp>)
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#else
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/serialization/data.hpp>
#include <pinocchio/serialization/model.hpp>
#endif
