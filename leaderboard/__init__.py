"""``noisy-leaderboard``: the paper's tables, learning curves and rliable aggregates from run dirs.

Modules: records (reading runs), metrics (pure functions on score arrays), tables (Markdown,
LaTeX, CSV), plots (learning curves), reported (the paper's own numbers), cli.
"""
