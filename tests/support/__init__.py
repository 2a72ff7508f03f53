"""Helpers shared by the tests (no tests here): the console scripts as subprocesses
(``commands``), a tiny pixel env the harness tests train on (``tinyenv``, made as
``support.tinyenv:HarnessTiny-v0`` with ``tests/`` on the path), the exact-resume check of an
agent (``resume``), benchmark scripts loaded as modules (``benchmarks``), small video files
(``videos``) and a seeded rollout's fingerprint (``rollouts``)."""
