#!/usr/bin/env python3
"""Build and install ROS 2 interface packages into this Python environment's prefix.

Usage: ``python tools/build_interfaces.py [--prefix P] [--build-dir B] [--force] PKG_DIR...``
(default prefix: ``sys.prefix``, i.e. the venv; default build directory ``build/interfaces``).

On a ROS 2 install, colcon builds ``parachute_ros_interfaces`` as any ament_cmake package. With ROS
from the PyPI wheels (``pip install .[interfaces]``: rosidl_default_generators, ament_cmake,
python_cmake_module, catkin_pkg, cmake, ...) there is no colcon and no ``setup.bash``; this script
does what they would:

1. The wheels' ``share/*/cmake/export_*__rosidl_generator_pyExport.cmake`` name the include
   directories of the machine that built the wheels (``/opt/python/cp311-cp311/...``); cmake's
   generate step refuses an imported target whose include directory does not exist. Each such
   path that does not exist here is replaced by this interpreter's (``sysconfig``) and numpy's
   (``numpy.get_include()``). Idempotent; files whose paths exist are left alone.
2. ``cmake`` configure with ``AMENT_PREFIX_PATH`` = the prefix and ``sys.prefix`` (where the
   wheels put ``share/<package>``), build and install into the prefix. A package installed into the venv's
   prefix needs no run-time environment: its Python package lands in site-packages and its
   libraries in ``<prefix>/lib`` next to the wheels' own.

A package is rebuilt only when its sources changed since the last install (a digest of the
package directory is kept in ``<prefix>/share/<package>/.source_digest``) or with ``--force``.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

EXPORT_GLOB = "share/*/cmake/export_*__rosidl_generator_pyExport.cmake"
INCLUDE_RE = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")')


class BuildError(RuntimeError):
    """A step of the build failed; the message names the package, the step and its output."""


def local_includes() -> list[str]:
    import numpy  # the build needs numpy's C headers, as rosidl_generator_py does at run time

    return [sysconfig.get_paths()["include"], numpy.get_include()]


def fix_exports(prefix: Path) -> int:
    """Replace include directories that do not exist in the wheels' export files; returns the
    number of files changed."""
    changed = 0
    good = ";".join(local_includes())
    for path in sorted(prefix.glob(EXPORT_GLOB)):
        text = path.read_text()

        def repl(m: re.Match[str]) -> str:
            dirs = [d for d in m.group(2).split(";") if d]
            if dirs and all(Path(d).is_dir() for d in dirs):
                return m.group(0)
            return m.group(1) + good + m.group(3)

        new = INCLUDE_RE.sub(repl, text)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


def package_name(pkg: Path) -> str:
    m = re.search(r"<name>\s*([^<\s]+)\s*</name>", (pkg / "package.xml").read_text())
    if m is None:
        raise BuildError(f"{pkg / 'package.xml'}: no <name>")
    return m.group(1)


def source_digest(pkg: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(p for p in pkg.rglob("*") if p.is_file()):
        h.update(str(path.relative_to(pkg)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _cmake() -> str:
    here = Path(sys.executable).parent / "cmake"  # the PyPI cmake wheel in this environment
    found = str(here) if here.is_file() else shutil.which("cmake")
    if found is None:
        raise BuildError("cmake not found: pip install 'cmake<4' (the [interfaces] extra) or install it")
    return found


def _run(cmd: list[str], *, env: dict[str, str], step: str, name: str) -> None:
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if res.returncode != 0:
        tail = "\n".join((res.stdout + res.stderr).splitlines()[-40:])
        raise BuildError(f"{name}: {step} failed (exit {res.returncode}): {' '.join(cmd)}\n{tail}")


def build(pkg: Path, *, prefix: Path, build_dir: Path, force: bool = False) -> bool:
    """Build and install ``pkg`` into ``prefix``; False when it was up to date."""
    name = package_name(pkg)
    digest = source_digest(pkg)
    stamp = prefix / "share" / name / ".source_digest"
    if not force and stamp.is_file() and stamp.read_text() == digest:
        return False
    underlay = Path(sys.prefix)  # where the wheels put the generators and the message packages
    for p in dict.fromkeys((prefix, underlay)):
        fix_exports(p)
    env = dict(os.environ)
    ament = [str(prefix), str(underlay), *(p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p)]
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(dict.fromkeys(ament))
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    work = build_dir / name
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    cmake = _cmake()
    _run([cmake, "-S", str(pkg), "-B", str(work), f"-DCMAKE_INSTALL_PREFIX={prefix}",
          f"-DCMAKE_PREFIX_PATH={prefix};{underlay}", f"-DPython3_EXECUTABLE={sys.executable}",
          f"-DPYTHON_EXECUTABLE={sys.executable}", "-DBUILD_TESTING=OFF", "-DCMAKE_BUILD_TYPE=Release"],
         env=env, step="configure", name=name)
    _run([cmake, "--build", str(work), "--parallel", "2"], env=env, step="build", name=name)
    _run([cmake, "--install", str(work)], env=env, step="install", name=name)
    stamp.write_text(digest)
    return True


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("packages", nargs="+", type=Path, help="interface package directories")
    ap.add_argument("--prefix", type=Path, default=Path(sys.prefix), help="install prefix (default: %(default)s)")
    ap.add_argument("--build-dir", type=Path, default=Path("build/interfaces"), help="cmake build trees")
    ap.add_argument("--force", action="store_true", help="rebuild even when the sources did not change")
    args = ap.parse_args(argv)
    try:
        for pkg in args.packages:
            t0 = time.monotonic()
            done = build(pkg.resolve(), prefix=args.prefix.resolve(), build_dir=args.build_dir.resolve(),
                         force=args.force)
            state = f"built and installed in {time.monotonic() - t0:.1f} s" if done else "up to date"
            print(f"{package_name(pkg)}: {state} ({args.prefix})")
    except (BuildError, OSError) as err:
        print(f"build_interfaces: error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
