"""The paper's claims, their verdict rule and the DMC evidence set's targets, for the docs' tables.

They live in ``leaderboard/claims.py`` (the results page of ``noisy-leaderboard --results`` renders
them too, and the leaderboard may not import scripts/); this module keeps the name
``scripts/doc_tables.py``, ``scripts/evidence_tables.py`` and the tests import them by.
"""

from __future__ import annotations

from leaderboard.claims import (  # noqa: F401  (re-exported)
    CLAIM_SEEDS,
    CLAIM_TASKS,
    CLAIMS,
    FURTHER_SEEDS,
    PAPER_VARIANTS,
    PROBE_TARGETS,
    TARGET_TASK,
    TIE_RTOL,
    best_separating_variant,
    claim_agents,
    claim_verdict,
    compare,
    lowest,
    lowest_of,
    per_seed,
    per_seed_values,
    separation,
    separation_of,
    target_rows,
    task_of,
    value_of,
    verdict_at_budget,
    with_further_seeds,
)
