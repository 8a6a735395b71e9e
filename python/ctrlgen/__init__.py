"""ctrlgen from Python: build a spec's generated laws as a Python module and simulate them.

    import ctrlgen
    flux3 = ctrlgen.build("specs/amb_flux3.toml")   # generate, compile, cache, import
    p, c = flux3.Params(), flux3.fl.Gains()
    out = flux3.fl.evaluate(p, c, [1e-4, 0.0, 2e-6])

`build()` runs the generator (`ctrlgen generate --python`), compiles the pybind11 module it
writes into a cache folder keyed by the spec's bytes, the generator and the compiler, and
imports it; a second call (in this process or another) imports the cached module. The module
binds the generated C++ headers: `flux3.fl` is the law `fl` in double, `flux3.f32.fl` in float.
`ctrlgen.simulate` closes the loop with SciPy. See docs/python.md.
"""

from . import build as build_module
from .build import build, BuildError

__all__ = ["build", "BuildError", "build_module"]
