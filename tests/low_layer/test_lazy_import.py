"""``import low_layer`` is cheap (numba loads when the first block runs); a caller can tell a block will compile."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import low_layer
from low_layer.jit import Compiled, cache_ready, compiled, inlined
from low_layer.loop import run_periods

ROOT = Path(__file__).resolve().parents[2]


def _python(code: str, **env: str) -> str:
    """Run ``code`` in a fresh interpreter on this checkout; its stdout."""
    full = {**os.environ, "PYTHONPATH": str(ROOT), **env}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=full, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_import_loads_neither_numba_nor_mujoco_and_still_registers_the_env() -> None:
    out = _python(
        "import sys, gymnasium, low_layer\n"
        "heavy = ('numba', 'llvmlite', 'mujoco', 'scipy', 'control', 'low_layer.block')\n"
        "print(*(name in sys.modules for name in heavy), low_layer.ENV_ID in gymnasium.registry)"
    )
    assert out == "False False False False False False True"


def test_the_package_s_names_load_their_modules_on_first_use() -> None:
    out = _python(
        "import sys, low_layer\n"
        "names = sorted(low_layer.CONTROLLERS)\n"
        "print('mujoco' in sys.modules, 'numba' in sys.modules, low_layer.jit.is_loaded(), names[0])\n"
        "print(low_layer.run_block.__module__, 'run_block' in dir(low_layer), 'run_block' in low_layer.__all__)"
    )
    assert out.splitlines() == ["True False False assist_as_needed", "low_layer.block True True"]
    with pytest.raises(AttributeError, match="run_blok"):
        low_layer.run_blok  # noqa: B018 (the attribute access is the test)
    for name in low_layer.__all__:
        assert getattr(low_layer, name) is not None
    # every lazy name is in __all__, and __all__ holds nothing else but the registration's
    assert sorted(n for names in low_layer._LAZY.values() for n in names) == sorted(
        set(low_layer.__all__) - {"ENV_ID", "register_env"}
    )


def test_compiled_functions_are_handles_until_first_use() -> None:
    assert isinstance(run_periods, Compiled)
    assert repr(run_periods) == "<compiled low_layer.loop.run_periods>"

    def twice(x: float) -> float:
        return 2.0 * x

    handle = compiled(twice)
    assert isinstance(handle, Compiled) and handle.__name__ == "twice" and handle(1.5) == 3.0
    assert handle(x=2.0) == 4.0
    with pytest.raises(TypeError, match="handle: expected a compiled function"):
        cache_ready(twice, (1.0,))


def _half(x: float) -> float:
    return 0.5 * x


_half_inlined = inlined(_half)


def _quarter(x: float) -> float:
    return _half_inlined(_half_inlined(x))


def test_an_inlined_handle_is_inlined_into_its_compiled_callers() -> None:
    assert _half_inlined.targetoptions["inline"] == "always"
    assert compiled(_half).targetoptions["inline"] == "never"
    quarter = compiled(_quarter)
    assert quarter(3.0) == 0.75


def test_compile_pending_with_an_empty_cache_compiles_nothing(tmp_path: Path) -> None:
    out = _python(
        "import low_layer\n"
        "from low_layer.loop import run_periods\n"
        "print(low_layer.compile_pending(), len(run_periods.dispatcher.overloads))",
        NUMBA_CACHE_DIR=str(tmp_path),
    )
    assert out == "True 0"


def test_compile_pending_is_false_once_the_loop_ran_here_and_in_a_new_process() -> None:
    low_layer.run_block("transparent", "passive", "mild", duration=0.05)
    assert low_layer.compile_pending() is False
    # the loop this process compiled (or loaded) sits in numba's cache for the next process
    assert _python("import low_layer; print(low_layer.compile_pending())") == "False"
