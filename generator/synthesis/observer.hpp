// The Observer: what an [[observer]] method produces and the lowering
// consumes, beside the Law. An observer reads the measured outputs y (the
// spec's [[output]]s its key `measurements` names, each a sensor's reading)
// and the inputs u the plant received over the period that ends with the
// measurement; it keeps its states in Memory; update() computes its signals
// in order, then every state's next value, and returns the estimate of each
// model state. Everything is a discrete map from one sample to the next:
// the period dt is a symbol of the expressions (`Observer::dt`), the value
// update() and prepare() are given.
#pragma once

#include "spec/model.hpp"
#include "synthesis/keys.hpp"
#include "synthesis/law.hpp"

#include <ginac/ginac.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ctrlgen {

// A value the observer keeps from one update to the next: a state estimate,
// an entry of a covariance (upper triangle), an input held.
struct ObserverState {
    std::string name;
    GiNaC::realsymbol symbol;
    double initial = 0;
    GiNaC::ex next;          // its value after update(), in the observer's symbols and signals
    std::string doc;
    std::string unit;
};

struct Observer {
    std::string name;
    std::string method;                    // "ekf", "high_gain"
    std::string doc;
    Location where;                        // the [[observer]] table
    // The outputs it reads, in the key's order: indices into Model::outputs,
    // and the symbols their readings are (named as the outputs) (a measurement vector).
    std::vector<size_t> measured;
    std::vector<GiNaC::realsymbol> measurement_symbols;
    // The plant's inputs it reads (every model input, in model order: the
    // input applied over the period before the measurement) are the model's
    // own symbols. Its gains and design constants (Gains, spec values as
    // defaults) and the period:
    std::vector<LawParameter> parameters;
    GiNaC::realsymbol dt{"dt"};
    // Named intermediates in order (a signal reads earlier ones); computed by
    // update(). A signal that reads only dt, the model's parameters and the
    // gains is computed by prepare(memory, dt) and kept in Memory instead.
    std::vector<Signal> signals;
    // Memory, in print order: the first Model::states.size() are the
    // estimates of the model's states, in model order (what update() returns
    // while it holds the estimate on a fault).
    std::vector<ObserverState> states;
    // The estimate of every model state, in model order: in the states,
    // signals, measurements and inputs. A state the measurements determine
    // (a known relation, e.g. a flux from the current and the gap) is its
    // relation, not a state of the observer.
    std::vector<GiNaC::ex> estimate;
    // Per measurement, what update() reports as its innovation (measured
    // minus predicted); empty: not reported (zeros).
    std::vector<GiNaC::ex> innovation;
    // Per model state, the range its estimate is clamped to before it is
    // returned (the high-gain observer's protection against peaking).
    std::vector<std::optional<std::pair<double, double>>> estimate_range;
    // Per model state: empty, or how the measurements determine it
    // ("x3 = y1*Ag*N*mu0/(2*(s0 - x1))"), for the header and derivation.md.
    std::vector<std::string> determined_by;
    std::vector<ReportItem> report;
    std::vector<std::string> warnings;
};

// What every observer method starts from: name, method, table, the
// measurements of the key `measurements` (required: a non-empty array of
// [[output]] names, none twice) and their symbols, and the
// per-state vectors sized to the model.
Observer start_observer(const Model& model, const ControllerRequest& request, const ControllerKeys& keys);
// `key = [v1, ..., vN]`: one finite number per entry of `names` (states or
// measurements, whose names the message lists); `fallback` when the key is
// absent, else a SpecError that it is missing. `positive`: every number > 0.
std::vector<double> numbers_per(const ControllerKeys& keys, const std::string& key, const std::vector<std::string>& names,
                                const std::optional<double>& fallback, bool positive);

// The observer of one [[observer]] table; an unknown method, key or name is a
// SpecError at its line. synthesis/observers.cpp holds the registry.
Observer synthesise_observer(const Model& model, const ControllerRequest& request);
std::vector<std::string> observer_method_names();

}  // namespace ctrlgen
