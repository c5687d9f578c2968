"""The compiled haptic loop: it computes what its Python source says, and compiles once."""

import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest

import glovebox_env  # noqa: F401
from glovebox_env.fidelity import fidelity_named
from glovebox_env.haptics.assist_channel import AssistCommand
from glovebox_env.haptics.haptic_kernel import run_ticks
from glovebox_env.haptics.master_params import MasterParams

# Every test here runs the loop for many ticks or compiles it in a child process.
pytestmark = pytest.mark.integration

# A scripted episode that takes every branch of the tick: free motion and contact, clutch,
# dead-man release, a command delay, and assist twists, pose targets and hand-backs.
SCENARIO = textwrap.dedent(
    """
    import sys
    import gymnasium as gym
    import numpy as np
    import glovebox_env
    from glovebox_env.haptics.assist_channel import AssistCommand
    from glovebox_env.haptics.master_params import MasterParams

    env = gym.make("Glovebox-v0", task="post_in", master_params=MasterParams(command_delay_s=0.004))
    observation, _ = env.reset(seed=3)
    core = env.unwrapped
    rng = np.random.default_rng(3)
    rows = []
    for step in range(150):
        if 40 <= step < 70:
            core.set_assist(AssistCommand(blend_weight=0.03 * (step - 39), twist_world=np.r_[0.05, 0.0, -0.02, 0.0, 0.0, 0.3]))
        elif 70 <= step < 90:
            target = np.asarray(core.physics.tcp_position_world_m()) + 0.03
            core.set_assist(AssistCommand(blend_weight=0.6, target_position_world_m=target, gripper_closure=0.4))
        else:
            core.set_assist(None)
        action = rng.uniform(-1.0, 1.0, 9)
        action[6] = 1.0 if 100 <= step < 110 else -1.0
        action[8] = -1.0 if 120 <= step < 125 else 1.0
        observation, _, _, _, info = env.step(action)
        rows.append(np.concatenate([observation[key].ravel().astype(float) for key in sorted(observation)]))
    np.save(sys.argv[1], np.array(rows))
    """
)


def _run_scenario(out, *, disable_jit):
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1" if disable_jit else "0"}
    subprocess.run([sys.executable, "-c", SCENARIO, str(out)], check=True, env=env, timeout=600)
    return np.load(out)


def test_the_compiled_ticks_compute_what_their_python_source_does(tmp_path):
    compiled = _run_scenario(tmp_path / "compiled.npy", disable_jit=False)
    interpreted = _run_scenario(tmp_path / "interpreted.npy", disable_jit=True)
    assert compiled.shape == interpreted.shape == (150, compiled.shape[1])
    assert np.all(np.isfinite(compiled))
    # The same arithmetic; only the 6x6 inverse and the small matrix products go through
    # different BLAS/LAPACK builds, which differ in the last bits.
    np.testing.assert_allclose(compiled, interpreted, rtol=0.0, atol=1e-9)
    # The episode moved the arm and the master: the comparison is not between two idle runs.
    assert np.ptp(compiled, axis=0).max() > 0.05


def test_the_loop_compiles_once_whatever_the_scenario():
    scenarios = [
        {"task": "post_in"},
        {"task": "grid_survey", **fidelity_named("fast").env_kwargs()},
        {"task": "place_floor", "master_params": MasterParams(command_delay_s=0.01)},
    ]
    for kwargs in scenarios:
        env = gym.make("Glovebox-v0", **kwargs)
        env.reset(seed=0)
        core = env.unwrapped
        for step in range(6):
            if step == 2:
                core.set_assist(AssistCommand(blend_weight=0.5, twist_world=np.zeros(6)))
            if step == 4:
                core.set_assist(AssistCommand(blend_weight=0.0))
            env.step(np.array([1, 0, 0, 0, 0, 1, -1, 1, 1]))  # integer actions, too
        env.close()
    # Arguments of drifting types would compile (and bind) a new overload each time.
    assert len(run_ticks.signatures) == 1


KERNEL_MODULE = textwrap.dedent(
    """
    import os
    import sys

    import numba

    import dependency
    from glovebox_env.sim.compiled import drop_stale_cache


    @numba.njit(cache=True)
    def compiled_value():
        return dependency.value()


    if os.environ.get("GUARD") == "1":
        drop_stale_cache(compiled_value, sources=[sys.modules[__name__], dependency])
    print(compiled_value())
    """
)
DEPENDENCY = textwrap.dedent(
    """
    from glovebox_env.sim.compiled import jitable


    @jitable
    def value():
        return {}
    """
)


def test_a_cached_build_is_dropped_when_an_inlined_module_changes(tmp_path):
    (tmp_path / "kernel.py").write_text(KERNEL_MODULE)

    def run(*, guard):
        env = {**os.environ, "PYTHONPATH": str(tmp_path), "GUARD": "1" if guard else "0", "NUMBA_DISABLE_JIT": "0"}
        result = subprocess.run(
            [sys.executable, "kernel.py"], cwd=tmp_path, env=env, check=True, capture_output=True, text=True
        )
        return float(result.stdout.strip())

    (tmp_path / "dependency.py").write_text(DEPENDENCY.format("1.0"))
    assert run(guard=True) == 1.0
    (tmp_path / "dependency.py").write_text(DEPENDENCY.format("2.0"))
    # Numba alone checks only kernel.py, which has not changed: it loads the stale build.
    assert run(guard=False) == 1.0
    assert run(guard=True) == 2.0
