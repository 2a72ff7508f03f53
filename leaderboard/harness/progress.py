"""Per-run progress bars (tqdm), optional TensorBoard scalars and the final summary table."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm.auto import tqdm


class RunProgress:
    """A tqdm bar over env steps showing env steps/s and the last evaluation's mean return."""

    def __init__(self, desc: str, total: int, initial: int = 0, position: int = 0, enabled: bool = True):
        self._bar = tqdm(
            total=total,
            initial=initial,
            desc=desc,
            unit="step",
            position=position,
            leave=True,
            dynamic_ncols=True,
            disable=not enabled,
            file=sys.stderr,
        )
        self._last_step = initial
        self._last_time = time.perf_counter()
        self.last_mean: float | None = None

    def update(self, env_step: int, last_mean: float | None = None) -> None:
        now = time.perf_counter()
        rate = (env_step - self._last_step) / max(now - self._last_time, 1e-9)
        self._last_step, self._last_time = env_step, now
        if last_mean is not None:
            self.last_mean = last_mean
        self._bar.update(max(env_step - self._bar.n, 0))
        postfix = {"steps/s": f"{rate:.0f}"}
        if self.last_mean is not None:
            postfix["eval"] = f"{self.last_mean:.1f}"
        self._bar.set_postfix(postfix, refresh=True)

    def close(self) -> None:
        self._bar.close()


class Scalars:
    """TensorBoard scalars under the run directory; a no-op when disabled."""

    def __init__(self, log_dir: Path | None) -> None:
        self._writer: Any = None
        if log_dir is not None:
            # Imported only when asked for: tensorboard pulls in a lot at import time.
            from torch.utils.tensorboard import SummaryWriter

            self._writer = SummaryWriter(log_dir=str(log_dir))

    def add(self, values: dict[str, float], step: int) -> None:
        if self._writer is None:
            return
        for key, value in values.items():
            if isinstance(value, (int, float)) and math.isfinite(value):
                self._writer.add_scalar(key, value, step)
        self._writer.flush()

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()


def summary_table(results: Sequence[Any]) -> str:
    """A plain-text table of run results (objects with env_id, agent, seed, state, ...)."""
    header = ("env", "agent", "seed", "state", "env steps", "final mean", "minutes")
    rows = [header]
    for r in results:
        final = "-" if r.final_mean is None else f"{r.final_mean:.2f}"
        rows.append((r.env_id, r.agent, str(r.seed), r.state, str(r.env_steps), final, f"{r.seconds / 60:.1f}"))
    widths = [max(len(row[i]) for row in rows) for i in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
