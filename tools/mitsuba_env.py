#!/usr/bin/env python3
"""Which libLLVM Dr.Jit's LLVM backend (Mitsuba's llvm_* variants, llvm_ad_rgb for
differentiable rendering) should load on this machine, and a check that it works.

Measured on Debian 12 with mitsuba 3.9.1 / drjit 1.5.0 (a prb render of Mitsuba's Cornell box and
its backward pass): libLLVM 15 (libllvm15) and 16 (libllvm16) abort the whole process while
compiling a kernel ("LLVM ERROR: Cannot select: ... f32 = fminimum"), which no Python code can
catch; libLLVM 19 (libllvm19, tools/setup.sh installs it) works. Dr.Jit finds some libLLVM by itself
(its own search order, not the newest), so we name the library through DRJIT_LIBLLVM_PATH.

    import mitsuba_env; mitsuba_env.configure()     # before `import mitsuba` / `import drjit`
    python3 tools/mitsuba_env.py                     # prints the library (exit 1: none usable)
    python3 tools/mitsuba_env.py --check             # also runs a tiny AD render in a subprocess
    source tools/mitsuba_env.sh                      # exports DRJIT_LIBLLVM_PATH for a shell
"""
import glob
import os
import re
import subprocess
import sys

MIN_WORKING = 17  # 15 and 16 abort (see above); 19 is the one measured to work
_PATTERNS = ["/usr/lib/x86_64-linux-gnu/libLLVM*.so*", "/usr/lib/aarch64-linux-gnu/libLLVM*.so*",
             "/usr/lib/llvm-*/lib/libLLVM*.so*"]


def _major(path: str):
    name = os.path.basename(path)
    m = re.match(r"libLLVM-(\d+)", name) or re.match(r"libLLVM\.so\.(\d+)", name)
    return int(m.group(1)) if m else None


def candidates():
    """(major version, path) of every libLLVM shared library found, newest first."""
    found = {}
    for pat in _PATTERNS:
        for p in glob.glob(pat):
            v = _major(p)
            if v is not None and os.path.isfile(p):
                found.setdefault(os.path.realpath(p), (v, p))
    return sorted(found.values(), key=lambda vp: (-vp[0], len(vp[1])))


def llvm_library():
    """The newest libLLVM of a version Dr.Jit can use here, or None."""
    for v, p in candidates():
        if v >= MIN_WORKING:
            return p
    return None


def configure() -> str:
    """Sets DRJIT_LIBLLVM_PATH (unless already set) and returns what it holds ('' if nothing usable).
    Call before mitsuba or drjit is imported."""
    if os.environ.get("DRJIT_LIBLLVM_PATH"):
        return os.environ["DRJIT_LIBLLVM_PATH"]
    p = llvm_library()
    if p:
        os.environ["DRJIT_LIBLLVM_PATH"] = p
    return p or ""


_PROBE = r"""
import mitsuba as mi
mi.set_variant("llvm_ad_rgb")
import drjit as dr
d = mi.cornell_box()
d["integrator"] = {"type": "prb"}
d["sensor"]["film"]["width"] = d["sensor"]["film"]["height"] = 16
scene = mi.load_dict(d)
params = mi.traverse(scene)
key = "red.reflectance.value"
dr.enable_grad(params[key])
params.update()
img = mi.render(scene, params, spp=2, seed=0)
dr.backward(dr.mean(dr.square(img)))
g = dr.grad(params[key])
print("ok", g)
"""


def check(timeout=300):
    """Runs a tiny llvm_ad_rgb render + backward pass in a subprocess (an LLVM failure aborts the
    process). Returns (ok, message)."""
    env = dict(os.environ)
    lib = configure()
    env["DRJIT_LIBLLVM_PATH"] = lib
    if not lib:
        found = ", ".join(f"{p} ({v})" for v, p in candidates()) or "none"
        return False, (f"no libLLVM >= {MIN_WORKING} found (found: {found}); "
                       "install libllvm19 (tools/setup.sh)")
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env,
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return False, f"llvm_ad_rgb probe with {lib} timed out after {timeout} s"
    if proc.returncode == 0 and proc.stdout.startswith("ok"):
        return True, f"llvm_ad_rgb works with DRJIT_LIBLLVM_PATH={lib}"
    tail = (proc.stderr or proc.stdout).strip().splitlines()
    why = next((l for l in tail if "LLVM ERROR" in l or "Error" in l), tail[-1] if tail else "no output")
    return False, f"llvm_ad_rgb fails with DRJIT_LIBLLVM_PATH={lib} (exit {proc.returncode}): {why}"


def main(argv):
    if "--check" in argv:
        ok, msg = check()
        print(msg)
        return 0 if ok else 1
    p = configure()
    if not p:
        print(f"no libLLVM >= {MIN_WORKING} found; install libllvm19", file=sys.stderr)
        return 1
    print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
