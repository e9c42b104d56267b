# Source this file: exports DRJIT_LIBLLVM_PATH for Mitsuba's llvm_* variants (llvm_ad_rgb), as
# tools/mitsuba_env.py chooses it (Debian 12: libLLVM 19; 15 and 16 abort). An existing
# DRJIT_LIBLLVM_PATH is kept.
#     source tools/mitsuba_env.sh && .venv/bin/python my_optimisation.py
_delight_tools="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if _delight_llvm="$(python3 "$_delight_tools/mitsuba_env.py")"; then
    export DRJIT_LIBLLVM_PATH="$_delight_llvm"
else
    echo "mitsuba_env: no usable libLLVM; llvm_* variants will not work (install libllvm19)" >&2
fi
unset _delight_tools _delight_llvm
