// FirmwareLaw: the law's lowered step() and the model's rate() and
// outputs(), run by the interpreter (lower/interpreter.hpp), as the firmware
// runs the generated headers.
#include "analysis/linearization.hpp"
#include "check/loop.hpp"
#include "lower/lower.hpp"
#include "symbolic/zero_test.hpp"

#include <algorithm>

namespace ctrlgen::check {

using V = lower::Value<double>;

double control_period(const Law& law) {
    return law.closed_loop && law.closed_loop->discrete && law.closed_loop->period > 0 ? law.closed_loop->period : kDefaultPeriod;
}

namespace {

std::vector<long> measured_indices(const Model& model, const Law& law) {
    std::vector<long> out;
    for (const Variable& v : law.measurements) {
        long index = -1;
        if (law.reads_outputs) {
            for (size_t k = 0; k < model.outputs.size(); ++k)
                if (model.outputs[k].name == v.name) index = -1 - static_cast<long>(k);
        } else {
            index = model.state_index(v.symbol);
        }
        if (index == -1 && !law.reads_outputs)
            throw std::logic_error("loop check: the law's measurement " + v.name + " is no state of the model");
        out.push_back(index);
    }
    return out;
}

// The bindings f takes of `all`: a function reads only its own arguments.
lower::Interpreter<double>::Bindings taken(const lower::Function& f, const lower::Interpreter<double>::Bindings& all) {
    lower::Interpreter<double>::Bindings out;
    for (const lower::Argument& a : f.arguments) {
        const auto it = all.find(a.name);
        if (it != all.end()) out.insert(*it);
    }
    return out;
}

// The law's own step(p, c, x|y, [r,] memory, dt) of the plain variant, the
// one that takes every argument: not the loop step() of a law with an
// estimator (which runs the observer too, on a Loop record).
const lower::Function& law_step(const lower::Module& module) {
    const lower::Function* found = nullptr;
    const auto rank = [](const lower::Function& f) { return std::make_pair(!f.forwarding, f.arguments.size()); };
    for (const lower::Function& f : module.functions) {
        if (f.name != "step" || !f.variant.empty()) continue;
        const bool reads_memory = std::any_of(f.arguments.begin(), f.arguments.end(), [](const lower::Argument& a) { return a.name == "memory"; });
        if (reads_memory && (!found || rank(f) > rank(*found))) found = &f;
    }
    if (!found) throw std::logic_error("loop check: the law's module has no step(..., memory, dt)");
    return *found;
}

}  // namespace

namespace {
// The model's module, lowered where the caller has none.
std::shared_ptr<const lower::Module> model_module_or_lowered(const Model& model, std::shared_ptr<const lower::Module> module) {
    return module ? module : std::make_shared<const lower::Module>(lower::lower_model(model));
}
}  // namespace

FirmwareLaw::FirmwareLaw(const Model& model, const Law& printed, double period, std::shared_ptr<const lower::Module> model_module)
    : model_(model), law_(printed), period_(period), model_module_(model_module_or_lowered(model, std::move(model_module))),
      law_module_(lower::lower_law(model, printed)), model_program_(*model_module_), law_program_(law_module_, model_module_.get()),
      step_(law_step(law_module_)), params_(law_program_.defaults("Params")), gains_(law_program_.defaults("Gains")),
      memory_(law_program_.defaults("Memory")), measured_(measured_indices(model, printed)) {
    reset(period);
}

void FirmwareLaw::reset(double period) {
    period_ = period;
    reference_ = law_.references.empty() ? V::none() : law_program_.defaults("Reference");
    // Memory{}, then prepare(memory, dt): the discretisation step() would compute in its first period.
    memory_ = law_program_.defaults("Memory");
    const lower::Function& prepare = law_program_.function("prepare");
    const lower::Interpreter<double>::Run prepared = law_program_.run(prepare, taken(prepare, {{"memory", memory_}, {"dt", V::scalar(period_)}}));
    if (prepared.outputs.count("memory")) memory_ = prepared.outputs.at("memory");
}

std::vector<double> FirmwareLaw::rate(const std::vector<double>& x, const std::vector<double>& u) const {
    const lower::Function& f = model_program_.function("rate");
    return model_program_
        .run(f, {{"p", params_}, {"x", V::vector(x)}, {"u", V::vector(u)}, {"d", model_program_.zero(f.arguments.at(3).type)}})
        .result.numbers;
}

std::vector<double> FirmwareLaw::measured(const std::vector<double>& x) const {
    std::vector<double> y, outputs;
    for (long index : measured_) {
        if (index >= 0) {
            y.push_back(x[static_cast<size_t>(index)]);
            continue;
        }
        if (outputs.empty()) outputs = model_program_.run("outputs", {{"p", params_}, {"x", V::vector(x)}}).result.numbers;
        y.push_back(outputs.at(static_cast<size_t>(-1 - index)));
    }
    return y;
}

Eigen::MatrixXd FirmwareLaw::measurement_jacobian(const std::vector<double>& x) const {
    const Eigen::Index n = static_cast<Eigen::Index>(model_.states.size());
    Eigen::MatrixXd C = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(measured_.size()), n);
    std::vector<GiNaC::ex> outputs;
    for (long index : measured_)
        if (index < 0) outputs.push_back(model_.outputs[static_cast<size_t>(-1 - index)].expr);
    if (outputs.empty()) {
        for (size_t i = 0; i < measured_.size(); ++i) C(static_cast<Eigen::Index>(i), measured_[i]) = 1;
        return C;
    }
    GiNaC::lst point = model_.parameter_values();
    for (size_t i = 0; i < x.size(); ++i) point.append(model_.states[i].symbol == x[i]);
    const GiNaC::matrix dh = linearization_expressions(model_, outputs).C;
    unsigned row = 0;
    for (size_t i = 0; i < measured_.size(); ++i) {
        const Eigen::Index r = static_cast<Eigen::Index>(i);
        if (measured_[i] >= 0) {
            C(r, measured_[i]) = 1;
            continue;
        }
        for (Eigen::Index j = 0; j < n; ++j) C(r, j) = exact_value_at(dh(row, static_cast<unsigned>(j)), point);
        ++row;
    }
    return C;
}

lower::Interpreter<double>::Run FirmwareLaw::run_step(const std::vector<double>& y, const std::vector<double>& z) const {
    V memory = memory_;
    for (size_t i = 0; i < law_.states.size(); ++i) memory.set(law_.states[i].name, V::scalar(z[i]));
    const std::string measured = law_.reads_outputs ? "y" : "x";
    lower::Interpreter<double>::Bindings all{{"p", params_}, {"c", gains_},           {measured, V::vector(y)},
                                             {"memory", memory}, {"dt", V::scalar(period_)}};
    if (!law_.references.empty()) all["r"] = reference_;
    return law_program_.run(step_, taken(step_, all));
}

FirmwareLaw::Step FirmwareLaw::step(const std::vector<double>& y, const std::vector<double>& z) const {
    const lower::Interpreter<double>::Run run = run_step(y, z);
    Step out{run.result.at("u").numbers, z, law_program_.mode_name(run.result.at("mode").whole)};
    const auto left = run.outputs.find("memory");
    for (size_t i = 0; i < law_.states.size() && left != run.outputs.end(); ++i)
        out.z[i] = left->second.at(law_.states[i].name).as_scalar();
    return out;
}

void FirmwareLaw::hold_memory(const std::vector<double>& y, const std::vector<double>& z) {
    const lower::Interpreter<double>::Run run = run_step(y, z);
    if (run.outputs.count("memory")) memory_ = run.outputs.at("memory");
}

void FirmwareLaw::set_reference(const std::vector<double>& set_point) {
    for (size_t i = 0; i < law_.references.size(); ++i) {
        std::vector<double> entries(law_.references[i].derivatives.size(), 0.0);
        entries[0] = set_point.at(i);
        reference_.set(law_.references[i].output, V::vector(entries));
    }
}

std::vector<double> FirmwareLaw::initial_states() const {
    std::vector<double> z;
    for (const ControllerState& s : law_.states) z.push_back(s.initial);
    return z;
}

FirmwareLoop::FirmwareLoop(const Model& model, const std::vector<FirmwareLaw*>& laws, double period)
    : model_(model), period_(period), laws_(laws) {
    std::vector<bool> driven(model.inputs.size(), false);
    for (FirmwareLaw* law : laws_) {
        law->reset(period);
        inputs_.emplace_back();
        for (const std::string& name : law->law().plant_inputs)
            for (size_t j = 0; j < model.inputs.size(); ++j)
                if (model.inputs[j].name == name) inputs_.back().push_back(j), driven[j] = true;
    }
    for (size_t j = 0; j < driven.size(); ++j)
        if (!driven[j]) held_.push_back(j);
    held_values_.assign(model.inputs.size(), 0.0);
}

void FirmwareLoop::hold_inputs_at(const std::vector<double>& u) { held_values_ = u; }

void FirmwareLoop::track_outputs_at(const std::vector<double>& x) {
    GiNaC::lst point = model_.parameter_values();
    for (size_t i = 0; i < x.size(); ++i) point.append(model_.states[i].symbol == x[i]);
    for (const auto& law : laws_) {
        std::vector<double> set_point;
        for (const Reference& ref : law->law().references) {
            double value = 0;
            for (const Output& y : model_.outputs)
                if (y.name == ref.output) value = exact_value_at(y.expr, point);
            set_point.push_back(value);
        }
        law->set_reference(set_point);
    }
}

size_t FirmwareLoop::law_states() const {
    size_t q = 0;
    for (const auto& law : laws_) q += law->law_states();
    return q + (observer_ ? observer_->states() + model_.inputs.size() : 0);
}

namespace {

// z of a law on an estimate: (the law's states, the observer's, the input over the last period).
struct EstimatedParts {
    std::vector<double> law, observer, applied;
};
EstimatedParts parts_of(const std::vector<double>& z, size_t q, size_t e) {
    const auto at = [&](size_t i) { return z.begin() + static_cast<long>(i); };
    return {std::vector<double>(at(0), at(q)), std::vector<double>(at(q), at(q + e)), std::vector<double>(at(q + e), z.end())};
}

}  // namespace

template <typename F>
void FirmwareLoop::per_law(const std::vector<double>& y, const std::vector<double>& z, F&& f) const {
    size_t iy = 0, iz = 0;
    for (size_t k = 0; k < laws_.size(); ++k) {
        const size_t r = laws_[k]->measurements(), q = laws_[k]->law_states();
        f(k, std::vector<double>(y.begin() + static_cast<long>(iy), y.begin() + static_cast<long>(iy + r)),
          std::vector<double>(z.begin() + static_cast<long>(iz), z.begin() + static_cast<long>(iz + q)));
        iy += r, iz += q;
    }
}

std::vector<double> FirmwareLoop::measured(const std::vector<double>& x) const {
    if (observer_) return observer_->sensed(x);
    std::vector<double> y;
    for (const auto& law : laws_) {
        const std::vector<double> part = law->measured(x);
        y.insert(y.end(), part.begin(), part.end());
    }
    return y;
}

Eigen::MatrixXd FirmwareLoop::measurement_jacobian(const std::vector<double>& x) const {
    if (observer_) return observer_->sensor_jacobian(x);
    std::vector<Eigen::MatrixXd> parts;
    Eigen::Index rows = 0;
    for (const auto& law : laws_) parts.push_back(law->measurement_jacobian(x)), rows += parts.back().rows();
    Eigen::MatrixXd C(rows, static_cast<Eigen::Index>(x.size()));
    Eigen::Index row = 0;
    for (const Eigen::MatrixXd& part : parts) C.middleRows(row, part.rows()) = part, row += part.rows();
    return C;
}

FirmwareLaw::Step FirmwareLoop::step(const std::vector<double>& y, const std::vector<double>& z) const {
    if (observer_) {
        const EstimatedParts parts = parts_of(z, laws_[0]->law_states(), observer_->states());
        const FirmwareObserver::Update estimate = observer_->update(y, parts.applied, parts.observer);
        const FirmwareLaw::Step s = laws_[0]->step(laws_[0]->measured(estimate.estimate), parts.law);
        FirmwareLaw::Step out{s.u, s.z, s.mode + "; observer " + estimate.mode};
        out.z.insert(out.z.end(), estimate.w.begin(), estimate.w.end());
        out.z.insert(out.z.end(), s.u.begin(), s.u.end());
        return out;
    }
    FirmwareLaw::Step out{held_values_, {}, {}};
    per_law(y, z, [&](size_t k, const std::vector<double>& yk, const std::vector<double>& zk) {
        const FirmwareLaw::Step s = laws_[k]->step(yk, zk);
        for (size_t i = 0; i < inputs_[k].size(); ++i) out.u[inputs_[k][i]] = s.u.at(i);
        out.z.insert(out.z.end(), s.z.begin(), s.z.end());
        out.mode += (k ? ", " : "") + s.mode;
    });
    return out;
}

void FirmwareLoop::hold_memory(const std::vector<double>& y, const std::vector<double>& z) {
    if (observer_) {
        const EstimatedParts parts = parts_of(z, laws_[0]->law_states(), observer_->states());
        const FirmwareObserver::Update estimate = observer_->update(y, parts.applied, parts.observer);
        laws_[0]->hold_memory(laws_[0]->measured(estimate.estimate), parts.law);
        return;
    }
    per_law(y, z, [&](size_t k, const std::vector<double>& yk, const std::vector<double>& zk) { laws_[k]->hold_memory(yk, zk); });
}

std::vector<double> FirmwareLoop::initial_states() const {
    std::vector<double> z;
    for (const auto& law : laws_) {
        const std::vector<double> part = law->initial_states();
        z.insert(z.end(), part.begin(), part.end());
    }
    if (observer_) {
        const std::vector<double> w = observer_->initial_states();
        z.insert(z.end(), w.begin(), w.end());
        z.insert(z.end(), held_values_.begin(), held_values_.end());
    }
    return z;
}

std::vector<std::string> FirmwareLoop::variable_names() const {
    std::vector<std::string> measurements, states;
    for (const auto& law : laws_) {
        const std::string of = laws_.size() > 1 ? " of " + law->law().name : "";
        for (const Variable& m : law->law().measurements) measurements.push_back("the measurement " + m.name + of);
        for (const ControllerState& s : law->law().states) states.push_back("the law's state " + s.name + of);
    }
    if (observer_) {
        measurements.clear();
        for (size_t k : observer_->observer().measured) measurements.push_back("the sensor " + model_.outputs[k].name);
        for (size_t k = 0; k < observer_->states(); ++k) states.push_back("the observer's state " + observer_->state(k).name);
        for (const Variable& u : model_.inputs) states.push_back("the input applied over the last period " + u.name);
    }
    measurements.insert(measurements.end(), states.begin(), states.end());
    return measurements;
}

std::vector<size_t> companions(const Model& model, const std::vector<Law>& laws, size_t which) {
    std::vector<bool> driven(model.inputs.size(), false);
    const auto drives = [&](const Law& law, bool mark) {
        bool any = false, clash = false;
        for (const std::string& name : law.plant_inputs)
            for (size_t j = 0; j < model.inputs.size(); ++j)
                if (model.inputs[j].name == name) (driven[j] ? clash : any) = true;
        if (mark && any && !clash)
            for (const std::string& name : law.plant_inputs)
                for (size_t j = 0; j < model.inputs.size(); ++j)
                    if (model.inputs[j].name == name) driven[j] = true;
        return any && !clash;
    };
    std::vector<size_t> out{which};
    drives(laws[which], true);
    for (const bool same_method : {true, false})
        for (size_t k = 0; k < laws.size(); ++k)
            if (k != which && (laws[k].method == laws[which].method) == same_method && drives(laws[k], false)) {
                drives(laws[k], true);
                out.push_back(k);
            }
    return out;
}

FirmwareObserver::FirmwareObserver(const Model& model, const Observer& observer, double period,
                                   std::shared_ptr<const lower::Module> model_module)
    : model_(model), observer_(observer), period_(period), model_module_(model_module_or_lowered(model, std::move(model_module))),
      module_(lower::lower_observer(model, observer)), model_program_(*model_module_), program_(module_, model_module_.get()),
      params_(program_.defaults("Params")), gains_(program_.defaults("Gains")) {
    for (size_t k = 0; k < observer.states.size(); ++k) varied_.push_back(k);
    reset(period);
}

std::vector<double> FirmwareObserver::every_state(const V& memory) const {
    std::vector<double> values;
    for (const ObserverState& state : observer_.states) values.push_back(memory.at(state.name).as_scalar());
    return values;
}

V FirmwareObserver::advanced(const std::vector<double>& y, const std::vector<double>& u, const V& memory) const {
    const lower::Function& f = program_.function("update");
    const lower::Interpreter<double>::Run run = program_.run(
        f, taken(f, {{"p", params_}, {"c", gains_}, {"y", V::vector(y)}, {"u", V::vector(u)}, {"memory", memory}, {"dt", V::scalar(period_)}}));
    return run.outputs.count("memory") ? run.outputs.at("memory") : memory;
}

// Newton's method on w = update(w) at (y, u) over every state, from memory_:
// the Jacobian by central differences of update() (steps 1e-7 of each
// state's size, at least 1e-3, as the loop's own fixed point takes them).
// The memory at the fixed point, where every state's residual is within
// 1e-12 of its size (at least 1e-3) and the fixed point attracts (every
// eigenvalue of the Jacobian inside the unit circle: the covariance the
// filter tends to, not another root of its Riccati equation); nullopt where
// the residual stops falling. `radius`: the largest |eigenvalue| of the
// Jacobian at memory_ (at least 1: a covariance that grows without bound
// where a mode is not observable, or tends to 0 where a state has no
// process noise, and has no steady state to find).
std::optional<V> FirmwareObserver::fixed_point(const std::vector<double>& y, const std::vector<double>& u, double& radius) const {
    const auto with = [&](const std::vector<double>& w) {
        V memory = memory_;
        for (size_t k = 0; k < w.size(); ++k) memory.set(observer_.states[k].name, V::scalar(w[k]));
        return memory;
    };
    const auto next = [&](const std::vector<double>& w) { return every_state(advanced(y, u, with(w))); };
    const auto vector = [](const std::vector<double>& v) { return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())); };
    std::vector<double> w = every_state(memory_);
    const Eigen::Index e = static_cast<Eigen::Index>(w.size());
    double last = INFINITY;  // the scaled residual of the iterate before
    for (int iteration = 0; iteration < 30; ++iteration) {
        const Eigen::VectorXd r = vector(next(w)) - vector(w);
        Eigen::MatrixXd J(e, e);
        for (Eigen::Index j = 0; j < e; ++j) {
            const double h = 1e-7 * std::max(std::abs(w[static_cast<size_t>(j)]), 1e-3);
            std::vector<double> plus = w, minus = w;
            plus[static_cast<size_t>(j)] += h, minus[static_cast<size_t>(j)] -= h;
            J.col(j) = (vector(next(plus)) - vector(next(minus))) / (2 * h);
        }
        if (!r.allFinite() || !J.allFinite()) return std::nullopt;
        const Eigen::VectorXcd z = Eigen::EigenSolver<Eigen::MatrixXd>(J, false).eigenvalues();
        const double largest = z.size() ? z.cwiseAbs().maxCoeff() : 0.0;
        if (iteration == 0) radius = largest;
        double scaled = 0;
        for (Eigen::Index i = 0; i < e; ++i) scaled = std::max(scaled, std::abs(r(i)) / std::max(std::abs(w[static_cast<size_t>(i)]), 1e-3));
        if (scaled <= 1e-12) return largest < 1 ? std::optional<V>(with(w)) : std::nullopt;
        if (!(scaled < last)) return std::nullopt;
        last = scaled;
        const Eigen::VectorXd step = (Eigen::MatrixXd::Identity(e, e) - J).completeOrthogonalDecomposition().solve(r);
        for (Eigen::Index i = 0; i < e; ++i) w[static_cast<size_t>(i)] += step(i);
    }
    return std::nullopt;
}

FirmwareObserver::Settling FirmwareObserver::settle(const std::vector<double>& y, const std::vector<double>& u, int periods) {
    Settling out;
    // A few periods into Newton's basin; where Newton finds no fixed point, plain periods follow, to
    // `periods` in all, or to a fifth of them where the filter has no steady state there.
    const int warmup = std::min(kNewtonAfter, periods / 5 - periods / 50);
    int k = 0;
    for (; k < warmup; ++k) memory_ = advanced(y, u, memory_);
    const std::optional<V> fixed = fixed_point(y, u, out.radius);
    out.steady = fixed.has_value();
    out.periods = out.steady ? k : out.radius >= 1 - 1e-6 ? periods / 5 : periods;
    std::vector<double> before;
    if (fixed) memory_ = *fixed;
    for (; !fixed && k < out.periods; ++k) {
        if (k == out.periods - out.periods / 10) before = every_state(memory_);
        memory_ = advanced(y, u, memory_);
    }
    if (fixed) before = every_state(memory_), memory_ = advanced(y, u, memory_);  // one period at the fixed point
    // The estimates are the states the measurement moves in one update (a covariance's next value does not
    // read it): varied from here on.
    std::vector<double> moved = y;
    for (double& v : moved) v += 1e-6 * std::max(std::abs(v), 1e-3);
    const V at = advanced(y, u, memory_), after_moving = advanced(moved, u, memory_);
    varied_.clear();
    for (size_t i = 0; i < observer_.states.size(); ++i)
        if (at.at(observer_.states[i].name).as_scalar() != after_moving.at(observer_.states[i].name).as_scalar()) varied_.push_back(i);
    // At the fixed point its residual, relative to the state's size as Newton took it (a covariance's
    // exact 0 that Newton leaves at 1e-27); else relative to the state itself.
    const std::vector<double> after = every_state(memory_);
    for (size_t i = 0; i < after.size() && i < before.size(); ++i)
        if (std::find(varied_.begin(), varied_.end(), i) == varied_.end())
            out.change = std::max(out.change, std::abs(after[i] - before[i]) / std::max(std::abs(after[i]), fixed ? 1e-3 : 1e-300));
    return out;
}

void FirmwareObserver::reset(double period) {
    period_ = period;
    memory_ = program_.defaults("Memory");
    const lower::Function& prepare = program_.function("prepare");
    const lower::Interpreter<double>::Run prepared = program_.run(prepare, taken(prepare, {{"memory", memory_}, {"dt", V::scalar(period_)}}));
    if (prepared.outputs.count("memory")) memory_ = prepared.outputs.at("memory");
}

std::vector<double> FirmwareObserver::sensed(const std::vector<double>& x) const {
    const std::vector<double> outputs = model_program_.run("outputs", {{"p", params_}, {"x", V::vector(x)}}).result.numbers;
    std::vector<double> y;
    for (size_t k : observer_.measured) y.push_back(outputs.at(k));
    return y;
}

Eigen::MatrixXd FirmwareObserver::sensor_jacobian(const std::vector<double>& x) const {
    std::vector<GiNaC::ex> outputs;
    for (size_t k : observer_.measured) outputs.push_back(model_.outputs[k].expr);
    GiNaC::lst point = model_.parameter_values();
    for (size_t i = 0; i < x.size(); ++i) point.append(model_.states[i].symbol == x[i]);
    const GiNaC::matrix dh = linearization_expressions(model_, outputs).C;
    Eigen::MatrixXd C(static_cast<Eigen::Index>(outputs.size()), static_cast<Eigen::Index>(x.size()));
    for (Eigen::Index i = 0; i < C.rows(); ++i)
        for (Eigen::Index j = 0; j < C.cols(); ++j) C(i, j) = exact_value_at(dh(static_cast<unsigned>(i), static_cast<unsigned>(j)), point);
    return C;
}

FirmwareObserver::Update FirmwareObserver::update(const std::vector<double>& y, const std::vector<double>& u,
                                                  const std::vector<double>& w) const {
    V memory = memory_;
    for (size_t i = 0; i < varied_.size(); ++i) memory.set(state(i).name, V::scalar(w[i]));
    const lower::Function& f = program_.function("update");
    const lower::Interpreter<double>::Run run = program_.run(
        f, taken(f, {{"p", params_}, {"c", gains_}, {"y", V::vector(y)}, {"u", V::vector(u)}, {"memory", memory}, {"dt", V::scalar(period_)}}));
    Update out{run.result.at("x").numbers, w, program_.mode_name(run.result.at("mode").whole)};
    const auto left = run.outputs.find("memory");
    for (size_t i = 0; i < varied_.size() && left != run.outputs.end(); ++i) out.w[i] = left->second.at(state(i).name).as_scalar();
    return out;
}

std::vector<double> FirmwareObserver::initial_states() const {
    std::vector<double> w;
    for (size_t i = 0; i < varied_.size(); ++i) w.push_back(memory_.at(state(i).name).as_scalar());
    return w;
}

}  // namespace ctrlgen::check
