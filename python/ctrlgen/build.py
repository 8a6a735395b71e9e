"""Generate, compile, cache and import the Python module of a spec (docs/python.md).

The cache key is the SHA-256 of everything the module's bytes depend on: the spec's bytes, the
generator (its --version and its executable's bytes: a rebuilt generator is another generator),
the runtime headers the module includes, the compiler (its --version), the flags and Python's
extension suffix. A module is built in a fresh folder and moved into place whole, so that two
processes building one spec at once both end up importing a complete module.
"""

import hashlib
import importlib.machinery
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

# -O1: the law's arithmetic is IEEE double either way on x86-64 (SSE2, no contraction), so the
# module equals the C++ law compiled at -O2 bit for bit; -O1 compiles in about 2/3 of -O2's time.
DEFAULT_FLAGS = ("-O1", "-std=c++17", "-shared", "-fPIC", "-fvisibility=hidden")

_PACKAGE = Path(__file__).resolve().parent
_loaded = {}  # cache key -> module: the second call in a process imports nothing


class BuildError(RuntimeError):
    """The generator refused the spec, or the compiler the module (the message says which and why)."""


def _generator(given):
    """The ctrlgen executable: given, $CTRLGEN_EXE, the source tree's build, the install's, or PATH's."""
    candidates = [given, os.environ.get("CTRLGEN_EXE"),
                  _PACKAGE.parent.parent / "build" / "generator" / "ctrlgen",   # source tree: python/ctrlgen
                  _PACKAGE.parents[3] / "bin" / "ctrlgen" if len(_PACKAGE.parents) > 3 else None,  # PREFIX/lib/pythonX/...
                  shutil.which("ctrlgen")]
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return Path(c).resolve()
    raise BuildError("no ctrlgen executable: give generator=..., set CTRLGEN_EXE, or put ctrlgen on PATH")


def _runtime_dir():
    """The folder holding ctrlgen/runtime.hpp and ctrlgen/python.hpp."""
    candidates = [os.environ.get("CTRLGEN_RUNTIME_DIR"), _PACKAGE.parent.parent / "runtime",
                  _PACKAGE / "include"]
    if len(_PACKAGE.parents) > 3:
        candidates.append(_PACKAGE.parents[3] / "include")
    for c in candidates:
        if c and (Path(c) / "ctrlgen" / "python.hpp").is_file():
            return Path(c).resolve()
    raise BuildError("no ctrlgen runtime (ctrlgen/python.hpp): set CTRLGEN_RUNTIME_DIR")


def _pybind11_includes():
    try:
        import pybind11
    except ImportError as e:
        raise BuildError(f"pybind11 is not importable by {sys.executable} (Debian: python3-pybind11): {e}") from e
    return [pybind11.get_include(), sysconfig.get_paths()["include"]]


def _sha256_file(path, h):
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)


def _key(spec_bytes, generator, runtime, cxx, flags):
    h = hashlib.sha256()
    for part in (spec_bytes, subprocess.run([str(generator), "--version"], capture_output=True).stdout,
                 subprocess.run([cxx, "--version"], capture_output=True).stdout,
                 " ".join(flags).encode(), sysconfig.get_config_var("EXT_SUFFIX").encode()):
        h.update(len(part).to_bytes(8, "little") + part)
    _sha256_file(generator, h)
    for header in sorted((runtime / "ctrlgen").glob("*.hpp")):
        _sha256_file(header, h)
    return h.hexdigest()


def _cache_root(cache):
    if cache:
        return Path(cache)
    if os.environ.get("CTRLGEN_CACHE"):
        return Path(os.environ["CTRLGEN_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "ctrlgen" / "python"


def _run(command, what):
    done = subprocess.run([str(c) for c in command], capture_output=True, text=True)
    if done.returncode != 0:
        raise BuildError(f"{what} failed (exit {done.returncode}):\n{done.stderr.strip()}")
    return done


def _compile(spec, generator, runtime, cxx, flags, folder):
    """Generates the spec into folder/src (kept: the headers the module binds, to read) and compiles its
    module into folder; returns the module's name."""
    source = folder / "src"
    _run([generator, "generate", "--python", spec, "-o", source], f"ctrlgen generate --python {spec}")
    models = [d for d in source.iterdir() if (d / "python_module.cpp").is_file()]
    if len(models) != 1:
        raise BuildError(f"ctrlgen generate --python {spec} wrote {len(models)} modules, not one")
    name = models[0].name
    includes = [f"-I{d}" for d in [runtime, *_pybind11_includes()]]
    target = folder / (name + sysconfig.get_config_var("EXT_SUFFIX"))
    _run([cxx, *flags, *includes, models[0] / "python_module.cpp", "-o", target], f"compiling the module of {spec}")
    (folder / "module.txt").write_text(name + "\n")
    return name


def _import(folder):
    name = (folder / "module.txt").read_text().strip()
    path = folder / (name + sysconfig.get_config_var("EXT_SUFFIX"))
    # pybind11 creates the submodules (NAME.law) through sys.modules: those of an earlier module of this
    # name (another spec's bytes, another selection) would be taken for this one's. Whoever holds the
    # earlier module keeps it working; sys.modules forgets it.
    for entry in [k for k in sys.modules if k == name or k.startswith(name + ".")]:
        del sys.modules[entry]
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def _selection(laws, double_only):
    """The -D flags that leave out of the module what the caller does not need (python_module.cpp's #if)."""
    flags = []
    if laws is not None:
        flags.append("-DCTRLGEN_PYTHON_SELECT")
        for name in laws:
            if not name.isidentifier():
                raise BuildError(f"laws: `{name}` is not a controller or observer name")
            flags.append(f"-DCTRLGEN_PYTHON_{name}")
    if double_only:
        flags.append("-DCTRLGEN_PYTHON_DOUBLE_ONLY")
    return flags


def build(spec, *, laws=None, double_only=False, cache=None, generator=None, cxx=None, flags=DEFAULT_FLAGS):
    """The Python module of `spec` (a path to its TOML file), built if the cache does not hold it.

    laws: the controllers and observers to bind (default all; a law's estimator comes with it): a
    module of the one law a script needs compiles in a fraction of the time of all of them;
    double_only: leave out the float module f32. cache: the cache folder (default $CTRLGEN_CACHE,
    else ~/.cache/ctrlgen/python); generator: the ctrlgen executable; cxx: the C++ compiler
    (default $CXX, else c++). Raises BuildError with the generator's or the compiler's message when
    either fails, and where a law asked for is not in the spec.
    """
    spec = Path(spec)
    try:
        spec_bytes = spec.read_bytes()
    except OSError as e:
        raise BuildError(f"{spec}: cannot be read: {e.strerror}") from e
    exe, runtime = _generator(generator), _runtime_dir()
    cxx = cxx or os.environ.get("CXX") or "c++"
    flags = tuple(flags) + tuple(_selection(laws, double_only))
    key = _key(spec_bytes, exe, runtime, cxx, flags)
    if key in _loaded:
        return _loaded[key]
    folder = _cache_root(cache) / key[:32]
    if not (folder / "module.txt").is_file():
        folder.parent.mkdir(parents=True, exist_ok=True)
        work = Path(tempfile.mkdtemp(prefix=key[:8] + "-", dir=folder.parent))
        try:
            _compile(spec.resolve(), exe, runtime, cxx, flags, work)
            try:
                os.replace(work, folder)  # whole, or not at all
            except OSError:
                if not (folder / "module.txt").is_file():  # not another process's complete module
                    raise
        finally:
            shutil.rmtree(work, ignore_errors=True)
    module = _import(folder)
    missing = [name for name in (laws or ()) if not hasattr(module, name)]
    if missing:
        raise BuildError(f"{spec}: no controller or observer {', '.join(missing)}")
    _loaded[key] = module
    return module
