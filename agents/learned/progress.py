"""Callbacks of assist training: a progress bar and fixed evaluation episodes."""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv
from tqdm import tqdm


class ProgressBar(BaseCallback):
    """A tqdm bar over the training budget [env steps] (SB3's own needs the rich package)."""

    def __init__(self, total_steps: int, *, disable: bool = False) -> None:
        super().__init__()
        self.total_steps = total_steps
        self.disable = disable
        self._bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self._bar = tqdm(total=self.total_steps, desc="train-assist", unit="step", disable=self.disable)

    def _on_step(self) -> bool:
        assert self._bar is not None
        self._bar.update(self.training_env.num_envs)
        return True

    def _on_training_end(self) -> None:
        if self._bar is not None:
            self._bar.close()


class CycleRestart(BaseCallback):
    """After each evaluation, rewind the evaluation env's episode cycle.

    Every evaluation then runs the same held-out episodes (persona and seed), so their returns
    are comparable.
    """

    def __init__(self, eval_env: VecEnv) -> None:
        super().__init__()
        self.eval_env = eval_env

    def _on_step(self) -> bool:
        self.eval_env.env_method("restart_cycle")
        return True
