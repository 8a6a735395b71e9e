"""The Python module of one spec against the C++ headers it binds (issue 26's targets).

    python3 tests/python/test_bindings.py SPEC     (CTest: python_bindings_SPEC)

Environment: CTRLGEN_EXE (the generator), CTRLGEN_CACHE (the module cache), CTRLGEN_SPECS (the
specs' folder), CTRLGEN_LAW_VALUES (the folder tests/python/law_values.cpp wrote: every model
and law of generated/ at 10^4 states of its operating region, evaluated by the C++ headers).

- the model's rate and outputs, and every law's measure() and evaluate() (u and the mode), equal
  the C++ values bit for bit in double at every point;
- the float module (f32) gives float32 arrays within float's rounding of the double law where
  the two are in one mode (and in one mode at almost every point): for the specs CTest runs with
  CTRLGEN_TEST_FLOAT=1;
- Params, Gains and the law's records carry the spec's names and docs; Mode is an enum.
"""

import os
import sys
import unittest
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "python"))
import ctrlgen  # noqa: E402

SPEC = os.environ.get("CTRLGEN_TEST_SPEC", "")
# The float module is built and checked where CTRLGEN_TEST_FLOAT is 1 (tests/python/python.cmake: a few
# specs that reach every kind of law; the module of every spec in float doubles the compile time).
FLOAT = os.environ.get("CTRLGEN_TEST_FLOAT", "1") == "1"
VALUES = Path(os.environ.get("CTRLGEN_LAW_VALUES", "."))


def module():
    # -O0: a quarter less compile time than build()'s -O1, and the same bits (x86-64's SSE2 double rounds
    # alike at every optimisation level: no contraction into multiply-adds, no x87).
    flags = ("-O0",) + tuple(f for f in ctrlgen.build_module.DEFAULT_FLAGS if not f.startswith("-O"))
    return ctrlgen.build(Path(os.environ["CTRLGEN_SPECS"]) / (SPEC + ".toml"), flags=flags, double_only=not FLOAT)


def rows(path, width):
    data = np.fromfile(path, dtype=np.float64)
    assert data.size % width == 0, f"{path}: {data.size} doubles, not rows of {width}"
    return data.reshape(-1, width)


def laws(m):
    return sorted(p.stem.split(".", 1)[1] for p in VALUES.glob(SPEC + ".*.bin") if not p.stem.endswith(".model"))


def region_state(m):
    """A state of the spec's operating region: the C++ table's first (the origin may be outside the
    model's domain: a thermistor at 0 K)."""
    return np.fromfile(VALUES / f"{SPEC}.model.bin", dtype=np.float64)[:m.kStates]


def shape_of(m, law):
    """What the law reads and computes: its measurement's size and its inputs' (a bearing axis's law drives
    two of the model's coils, not all of them)."""
    p = m.Params()
    y = law.measure(p, region_state(m))
    return len(y), len(law.evaluate(p, law.Gains(), y, law.Memory()).u)


def same_bits(a, b):
    return np.array_equal(np.asarray(a, dtype=np.float64).view(np.uint64), np.asarray(b, dtype=np.float64).view(np.uint64))


class Bindings(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.m = module()

    def test_model_equals_the_cpp_model_bit_for_bit(self):
        m = self.m
        n, k, q, o = m.kStates, m.kInputs, m.kDisturbances, m.kOutputs
        table = rows(VALUES / f"{SPEC}.model.bin", n + k + q + n + o)
        self.assertEqual(len(table), 10000)
        p = m.Params()
        for row in table:
            x, u, d = row[:n], row[n:n + k], row[n + k:n + k + q]
            rate = m.rate(p, x, u, d)
            self.assertTrue(same_bits(rate, row[n + k + q:n + k + q + n]), f"rate at x = {x}: {rate}")
            self.assertTrue(same_bits(m.outputs(p, x), row[n + k + q + n:]), f"outputs at x = {x}")
        self.assertEqual(m.state_jacobian(p, table[0, :n], table[0, n:n + k], table[0, n + k:n + k + q]).shape, (n, n))

    def test_every_law_equals_the_cpp_law_bit_for_bit(self):
        m = self.m
        names = laws(m)
        self.assertTrue(names, f"no law values for {SPEC} in {VALUES}")
        p = m.Params()
        for name in names:
            law = getattr(m, name)
            c = law.Gains()
            y_size, u_size = shape_of(m, law)
            table = rows(VALUES / f"{SPEC}.{name}.bin", y_size + u_size + 1)
            for row in table:
                y = row[:y_size]
                out = law.evaluate(p, c, y, law.Memory())
                self.assertTrue(same_bits(out.u, row[y_size:-1]), f"{name}: u at y = {y}: {out.u} against {row[y_size:-1]}")
                self.assertEqual(int(out.mode), int(row[-1]), f"{name}: mode at y = {y}")

    def test_float_module_agrees_within_floats_rounding(self):
        if not FLOAT:
            self.skipTest("the float module of this spec is not built (CTRLGEN_TEST_FLOAT=0)")
        m = self.m
        p64, p32 = m.Params(), m.f32.Params()
        for name in laws(m):
            law64 = getattr(m, name)
            if hasattr(law64, "float_refused"):
                self.assertFalse(hasattr(m.f32, name))
                continue
            law32 = getattr(m.f32, name)
            c64, c32 = law64.Gains(), law32.Gains()
            y_size, u_size = shape_of(m, law64)
            table = rows(VALUES / f"{SPEC}.{name}.bin", y_size + u_size + 1)[:200]
            same_mode = 0
            for row in table:
                y = row[:y_size]
                out64 = law64.evaluate(p64, c64, y, law64.Memory())
                out32 = law32.evaluate(p32, c32, y.astype(np.float32), law32.Memory())
                self.assertEqual(out32.u.dtype, np.float32)
                if int(out32.mode) != int(out64.mode):
                    continue
                same_mode += 1
                scale = 1 + np.abs(out64.u)
                # float's rounding of the law's terms: 1e-3 of the input's scale leaves room for the
                # cancellation of a law's large terms (a bearing's voltages of opposite sign).
                self.assertTrue(np.all(np.abs(out32.u - out64.u) <= 1e-3 * scale * np.max(scale)),
                                f"{name} at y = {y}: float {out32.u}, double {out64.u}")
            self.assertGreaterEqual(same_mode, 0.9 * len(table), f"{name}: float and double in one mode")

    def test_wrong_calls_are_python_exceptions_naming_the_field(self):
        m = self.m
        p = m.Params()
        x, u, d = np.zeros(m.kStates), np.zeros(m.kInputs), np.zeros(m.kDisturbances)
        with self.assertRaisesRegex(ValueError, rf"^x: expected shape \({m.kStates},\), got \({m.kStates + 1},\)$"):
            m.rate(p, np.zeros(m.kStates + 1), u, d)
        bad = x.copy()
        bad[-1] = np.nan
        with self.assertRaisesRegex(ValueError, rf"^x\[{m.kStates - 1}\] = nan is not finite$"):
            m.outputs(p, bad)
        if p._fields:  # a model without parameters (the unicycle) has none to refuse
            first = p._fields[0]
            with self.assertRaisesRegex(ValueError, rf"^Params\.{first} = inf is not finite$"):
                setattr(p, first, float("inf"))
        with self.assertRaises(TypeError):
            m.rate(p, x, u)  # d missing: no overload

    def test_records_carry_the_specs_names_and_docs(self):
        m = self.m
        p = m.Params()
        self.assertEqual(tuple(m.Params._fields), tuple(p._fields))
        for field in p._fields:
            self.assertTrue(getattr(type(p), field).__doc__ is not None)
        self.assertEqual(len(m.state_names), m.kStates)
        for name in laws(m):
            law = getattr(m, name)
            self.assertIn("fault", law.Mode.__members__, name)
            out = law.evaluate(p, law.Gains(), law.measure(p, region_state(m)), law.Memory())
            self.assertIsInstance(out.mode, law.Mode)


if __name__ == "__main__":
    if len(sys.argv) > 1 and not sys.argv[1].startswith("-"):
        SPEC = sys.argv.pop(1)
    unittest.main()
