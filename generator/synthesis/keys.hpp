// Reading a [[controller]] table's method-specific keys, with errors that name
// the file, line, controller and key.
#pragma once

#include "spec/model.hpp"

#include <complex>
#include <string>
#include <vector>

namespace ctrlgen {

class ControllerKeys {
public:
    // Rejects every key not in `allowed`. `table`: what the messages call the
    // table ("[[observer]]" for an observer's keys).
    ControllerKeys(const Model& model, const ControllerRequest& request, std::vector<std::string> allowed,
                   std::string table = "[[controller]]");

    const Value* get(const std::string& key) const { return request_.keys.find(key); }
    std::string owner() const { return table_ + " `" + request_.name + "`"; }
    [[noreturn]] void fail(const Value& at, const std::string& key, const std::string& what) const;
    [[noreturn]] void fail(const std::string& what) const;

    // `outputs = [...]`: indices into model.outputs; all outputs when absent.
    std::vector<size_t> outputs() const;
    double number(const Value& v, const std::string& key) const;
    std::string string(const Value& v, const std::string& key) const;
    bool boolean(const Value& v, const std::string& key) const;
    // A true/false key, false when absent.
    bool flag(const std::string& key) const;
    // `zero_dynamics = "accept_unstable"`: generate a law whose zero dynamics
    // are unstable or undecided (with a warning); absent or "refuse": refuse it.
    bool accepts_unstable_zero_dynamics() const;
    // Rejects keys of a sub-table not in `allowed`.
    void check_table(const Value& table, const std::string& key, const std::vector<std::string>& allowed) const;
    // An array of arrays of numbers, one row per output.
    std::vector<std::vector<double>> number_rows(const Value& v, const std::string& key) const;
    // Poles: per output an array of numbers (real poles) or [re, im] pairs
    // (re +- i im, counting twice).
    std::vector<std::vector<std::complex<double>>> pole_rows(const Value& v, const std::string& key) const;

    const Model& model() const { return model_; }
    const ControllerRequest& request() const { return request_; }

private:
    const Model& model_;
    const ControllerRequest& request_;
    std::string table_;
};

// Coefficients alpha^0..alpha^(r-1) of prod (s - p) = s^r + alpha^(r-1) s^(r-1) + ... + alpha^0.
std::vector<double> characteristic_coefficients(const std::vector<std::complex<double>>& poles);
// Roots of s^r + alpha^(r-1) s^(r-1) + ... + alpha^0, computed on the
// polynomial scaled to roots of magnitude about 1 (s = sigma s', sigma the
// geometric mean root magnitude), so that wide magnitudes (poles -1000 to
// -5000) keep the eigenvalue problem well conditioned. Sorted by real part,
// largest first. Still approximate for high orders (roots -1..-16).
std::vector<std::complex<double>> characteristic_roots(const std::vector<double>& alpha);

// The Routh-Hurwitz test of s^r + alpha^(r-1) s^(r-1) + ... + alpha^0 in
// exact rational arithmetic (the doubles converted exactly): it holds for
// any order and magnitudes, where roots computed in double do not.
struct RouthHurwitz {
    bool hurwitz = false;
    // A zero in the first column: roots on the imaginary axis, or symmetric
    // about it; then sign_changes does not count the roots.
    bool degenerate = false;
    int sign_changes = 0;  // otherwise: the number of roots in the right half-plane
};
RouthHurwitz routh_hurwitz(const std::vector<double>& alpha);

}  // namespace ctrlgen
