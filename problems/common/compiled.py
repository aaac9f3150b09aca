"""CasADi Functions code-generated to C, compiled with the system C compiler and loaded with
``casadi.external``, with a disk cache of the compiled libraries.

Why: CasADi evaluates SX Functions in its virtual machine, one instruction at a time. The
same Function as compiled C can be several times faster (measured on 481 windows of the
smoother's per-window blocks, gcc 12 ``-O1``: the frame block 12x, the pair block 3x) and
gives the same numbers bit for bit: the C performs the same IEEE double operations in the
same order (no ``-ffast-math``; ``-ffp-contract=off``: no fused multiply-add). Compiling
costs time that grows faster than the Function (3.7 s CPU for 41 000 instructions, 15 s for
121 000, more than 220 s unfinished for 825 000: why the smoother does not compile its
blocks), so a library is cached on disk and the compiler can run in the background
(:class:`Compilation`) while the caller goes on with the VM.

The cache: ``$PHYSMOTION_CACHE`` or ``$XDG_CACHE_HOME/physmotion/compiled`` or
``~/.cache/physmotion/compiled``; one library per hash of (the generated C, the compiler
flags, the compiler's identity, casadi's version), written to a temporary file in the cache
directory and renamed into place (atomic: two processes compiling the same C each write their
own file, one rename wins, a reader never sees half a library). ``PHYSMOTION_COMPILE=0``
turns compiling off (the VM everywhere); without a compiler, or where the compiler or the
loader fails, the plain Functions (the VM) are used: the numbers are the same either way.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import signal
import subprocess
import tempfile
from pathlib import Path
from typing import Sequence

import casadi as ca

ENV_SWITCH = "PHYSMOTION_COMPILE"
"""Environment variable: ``0`` (or ``off``, ``no``, ``false``) turns compiling off."""
ENV_CACHE = "PHYSMOTION_CACHE"
"""Environment variable: the cache directory (default under ``$XDG_CACHE_HOME`` or ``~/.cache``)."""
FLAGS = ("-O1", "-ffp-contract=off", "-shared", "-fPIC")
"""Default compiler flags: -O1 (the smoother's frame block: -O2 took 7x longer to compile and
ran no faster; -O0 ran half as fast, and its 825 000-instruction Jacobian block slower than the VM)."""


def compiling_enabled() -> bool:
    """False where ``PHYSMOTION_COMPILE`` says off or no C compiler is on the PATH."""
    if os.environ.get(ENV_SWITCH, "1").strip().lower() in ("0", "off", "no", "false"):
        return False
    return compiler() is not None


def compiler() -> str | None:
    """The C compiler on the PATH (gcc, else cc), or None."""
    return shutil.which("gcc") or shutil.which("cc")


def cache_dir() -> Path:
    """The directory of the compiled libraries (module docstring); not created here."""
    if os.environ.get(ENV_CACHE):
        return Path(os.environ[ENV_CACHE])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "physmotion" / "compiled"


def _compiler_identity(cc: str) -> str:
    try:
        return subprocess.run([cc, "--version"], capture_output=True, text=True, check=True).stdout.splitlines()[0]
    except (OSError, subprocess.CalledProcessError, IndexError):
        return cc


class Compilation:
    """The ``functions`` compiled into one shared library named after ``name``: taken from the
    cache, or compiled by a child process started here (``background``: without waiting;
    :meth:`functions` then answers None until it is done). ``functions()`` gives
    ``{f.name(): external f}`` once the library is there, None while it compiles, and None
    for good if compiling is off or failed (the caller keeps its plain Functions)."""

    def __init__(self, functions: Sequence[ca.Function], name: str, background: bool = True,
                 flags: Sequence[str] = FLAGS):
        self.names = [f.name() for f in functions]
        self.library: Path | None = None
        self.error: str | None = None
        self._child: subprocess.Popen | None = None
        self._tmp: Path | None = None
        self._loaded: dict[str, ca.Function] | None = None
        cc = compiler()
        if not compiling_enabled() or cc is None:
            self.error = "compiling is off" if cc is not None else "no C compiler on the PATH"
            return
        with tempfile.TemporaryDirectory(prefix="physmotion_codegen_") as tmp:
            generator = ca.CodeGenerator(f"{name}.c", {"with_header": False})
            for f in functions:
                generator.add(f)
            generator.generate(tmp + os.sep)
            source = Path(tmp, f"{name}.c").read_bytes()
        flags = tuple(flags)
        digest = hashlib.sha256(b"\0".join([source, " ".join(flags).encode(), _compiler_identity(cc).encode(),
                                            ca.__version__.encode()])).hexdigest()[:24]
        directory = cache_dir()
        self.library = directory / f"{name}-{digest}.so"
        if self.library.exists():
            return
        try:
            directory.mkdir(parents=True, exist_ok=True)
            fd, c_file = tempfile.mkstemp(prefix=f".{name}-{digest}.", suffix=".c", dir=directory)
            with os.fdopen(fd, "wb") as handle:
                handle.write(source)
            self._source = Path(c_file)
            self._tmp = self._source.with_suffix(".so")
            self._child = subprocess.Popen([cc, *flags, "-o", str(self._tmp), c_file, "-lm"],
                                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                           preexec_fn=lambda: os.nice(10), start_new_session=True)
        except OSError as exc:                           # read-only cache, no space: the VM
            self.error, self.library = f"cannot compile: {exc}", None
            return
        if not background:
            self._child.wait()

    def functions(self) -> dict[str, ca.Function] | None:
        """The loaded external Functions, or None (still compiling, off or failed)."""
        if self._loaded is not None or self.library is None:
            return self._loaded
        if self._child is not None:
            if self._child.poll() is None:
                return None
            self._finish()
            if self.library is None:
                return None
        try:
            self._loaded = {n: ca.external(n, str(self.library)) for n in self.names}
        except RuntimeError as exc:                      # a library that does not load: the VM
            self.error, self.library = f"cannot load {self.library}: {exc}", None
        return self._loaded

    def wait(self) -> dict[str, ca.Function] | None:
        """:meth:`functions` after the compiler (if running) has finished."""
        if self._child is not None and self._child.poll() is None:
            self._child.wait()
        return self.functions()

    def _finish(self) -> None:
        child, self._child = self._child, None
        err = child.stderr.read().decode(errors="replace") if child.stderr else ""
        child.stderr and child.stderr.close()
        try:
            if child.returncode == 0:
                os.replace(self._tmp, self.library)      # atomic: a reader sees the whole library or none
            else:
                self.error, self.library = f"compiler failed ({child.returncode}): {err.strip()[:200]}", None
        finally:
            for path in (self._tmp, self._source):
                if path is not None and path.exists():
                    path.unlink()

    def close(self) -> None:
        """Stop a compiler still running (its partial output removed; nothing cached)."""
        if self._child is not None and self._child.poll() is None:
            os.killpg(self._child.pid, signal.SIGTERM)      # the driver and the compiler proper (cc1)
            self._child.wait()
            self._finish()
            self.library = None


def compile_functions(functions: Sequence[ca.Function], name: str, compile_c: bool = True,
                      flags: Sequence[str] = FLAGS) -> dict[str, ca.Function]:
    """``{f.name(): f}`` compiled with ``flags`` (waiting for the compiler, or from the cache)
    when ``compile_c`` and compiling is on; the plain Functions otherwise or where compiling fails."""
    plain = {f.name(): f for f in functions}
    if not compile_c:
        return plain
    return Compilation(functions, name, background=False, flags=flags).functions() or plain
