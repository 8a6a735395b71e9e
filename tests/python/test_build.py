"""ctrlgen.build() and python3 -m ctrlgen build (issue 26, item 2).

    python3 tests/python/test_build.py      (CTest: python_build)

- a second build of the same spec, in this process or another, compiles nothing: it succeeds
  with a compiler that would fail (`false`), and returns the same module in this process;
- another spec byte is another key: a new module, compiled (here: refused by that compiler);
- a spec the generator refuses, a missing file, a law not in the spec: BuildError saying so;
- python3 -m ctrlgen build prints the module's path (exit 0), or the message (exit 1).
"""

import os
import shutil
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))
import ctrlgen  # noqa: E402

SPECS = Path(os.environ.get("CTRLGEN_SPECS", ROOT / "specs"))


class Build(unittest.TestCase):
    def setUp(self):
        self.scratch = Path(tempfile.mkdtemp(prefix="ctrlgen-build-"))
        self.cache = self.scratch / "cache"
        self.spec = self.scratch / "tank_level.toml"
        shutil.copy(SPECS / "tank_level.toml", self.spec)

    def tearDown(self):
        shutil.rmtree(self.scratch, ignore_errors=True)

    def build(self, **kwargs):
        return ctrlgen.build(self.spec, cache=self.cache, double_only=True, **kwargs)

    def test_the_second_build_compiles_nothing(self):
        # The compiler through a wrapper that counts its runs.
        runs = self.scratch / "compiler_runs"
        wrapper = self.scratch / "cxx"
        wrapper.write_text(f"#!/bin/sh\ncase \"$1\" in --version) ;; *) echo run >> {runs} ;; esac\n"
                           f"exec {os.environ.get('CXX', 'c++')} \"$@\"\n")
        wrapper.chmod(0o755)
        start = time.monotonic()
        first = self.build(cxx=str(wrapper))
        cold = time.monotonic() - start
        self.assertEqual(first.__name__, "tank_level")
        self.assertEqual(runs.read_text().count("run"), 1)
        self.assertIs(self.build(cxx=str(wrapper)), first, "the same module, from this process's memory")
        # Another process: the cached module is imported, the compiler not run.
        script = ("import sys; sys.path.insert(0, %r); import ctrlgen; "
                  "m = ctrlgen.build(%r, cache=%r, double_only=True, cxx=%r); print(m.__file__)"
                  % (str(ROOT / "python"), str(self.spec), str(self.cache), str(wrapper)))
        start = time.monotonic()
        done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
        warm = time.monotonic() - start
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertEqual(done.stdout.strip(), first.__file__)
        self.assertEqual(runs.read_text().count("run"), 1, "no compilation in the second process")
        print(f"tank_level: cold build {cold:.2f} s, a new process importing it from the cache {warm:.2f} s")
        # One more byte in the spec: another key, so another compilation.
        self.spec.write_text(self.spec.read_text() + "\n# another comment\n")
        second = self.build(cxx=str(wrapper))
        self.assertEqual(runs.read_text().count("run"), 2)
        self.assertNotEqual(second.__file__, first.__file__)
        self.assertEqual(first.level_pi.Gains().__class__.__name__, "Gains", "the first module still works")

    def test_refusals_are_build_errors(self):
        with self.assertRaisesRegex(ctrlgen.BuildError, "cannot be read"):
            ctrlgen.build(self.scratch / "missing.toml", cache=self.cache)
        self.spec.write_text(self.spec.read_text() + '\n[[controller]]\nname = "bad"\nmethod = "frobnicate"\n')
        with self.assertRaisesRegex(ctrlgen.BuildError, r"ctrlgen generate --python .*failed(.|\n)*unknown method `frobnicate`"):
            self.build()
        with self.assertRaisesRegex(ctrlgen.BuildError, "`level-pi` is not a controller or observer name"):
            self.build(laws=["level-pi"])

    def test_a_law_not_in_the_spec_is_refused(self):
        with self.assertRaisesRegex(ctrlgen.BuildError, "no controller or observer nothing"):
            self.build(laws=["level_pi", "nothing"])

    def test_module_entry_point(self):
        environment = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
        done = subprocess.run([sys.executable, "-m", "ctrlgen", "build", str(self.spec), "--cache", str(self.cache),
                               "--double-only", "--laws", "level_pi"],
                              capture_output=True, text=True, env=environment)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertTrue(done.stdout.strip().endswith(".so"), done.stdout)
        self.assertTrue(Path(done.stdout.strip()).is_file())
        done = subprocess.run([sys.executable, "-m", "ctrlgen", "build", str(self.scratch / "missing.toml")],
                              capture_output=True, text=True, env=environment)
        self.assertEqual(done.returncode, 1)
        self.assertIn("ctrlgen build: ", done.stderr)
        self.assertIn("cannot be read", done.stderr)


if __name__ == "__main__":
    unittest.main()
