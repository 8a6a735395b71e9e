// The observer methods: one file each in this folder, each returning an
// Observer (synthesis/observer.hpp). The registry is synthesis/observers.cpp.
#pragma once

#include "spec/model.hpp"
#include "synthesis/observer.hpp"

namespace ctrlgen {

// Discrete extended Kalman filter (synthesis/ekf_observer.cpp).
Observer ekf_observer(const Model& model, const ControllerRequest& request);

// High-gain observer in the observability normal form, its estimates
// projected onto the model's region (synthesis/high_gain_observer.cpp).
Observer high_gain_observer(const Model& model, const ControllerRequest& request);

}  // namespace ctrlgen
