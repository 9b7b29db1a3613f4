"""The optional native part of phongcast: pyhost/phongcast/embree_packets.c (with refine.c and
blind_spot.c), built as a plain shared library next to the package (no Python.h, no PyInit_:
phongcast.embree loads it with ctypes). The compiler is `zig cc` from the ziglang build
requirement (pyproject.toml), which pip installs into its isolated build environment only: the
build needs no system compiler and the installed environment holds none. The extension is
optional: where it fails to build, pip says so and the install goes on, and phongcast traces
with embreex's loop (one warning).
Everything else about the package is in pyproject.toml."""

import os
import sys
import tempfile

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ZIG = [sys.executable, "-m", "ziglang", "cc"]
# -ffp-contract=off: no FMA, so that the shim's rays equal CameraFrame.directions bit for bit
CFLAGS = ["-O2", "-fPIC", "-ffp-contract=off", "-fno-math-errno"]


class ZigBuildExt(build_ext):
    def build_extensions(self) -> None:
        # zig's caches go to a temporary folder, not the user's ~/.cache/zig
        cache = tempfile.mkdtemp(prefix="phongcast-zig-")
        os.environ.setdefault("ZIG_GLOBAL_CACHE_DIR", cache)
        os.environ.setdefault("ZIG_LOCAL_CACHE_DIR", cache)
        self.compiler.set_executables(compiler=[*ZIG, *CFLAGS], compiler_so=[*ZIG, *CFLAGS],
                                      linker_so=[*ZIG, "-shared", "-nostdlib"])
        super().build_extensions()

    def get_export_symbols(self, ext: Extension) -> list[str]:
        return []  # not a CPython module: no PyInit_ to export


setup(ext_modules=[Extension("phongcast._embree_packets", ["pyhost/phongcast/embree_packets.c",
                                                         "pyhost/phongcast/refine.c",
                                                         "pyhost/phongcast/blind_spot.c"],
                             optional=True)],
      cmdclass={"build_ext": ZigBuildExt})
