"""DreamerV3 on the kit: ``config`` (its fields and size presets), ``networks`` (its LayerNorm
and SiLU encoder, decoder and MLPs), ``ops`` (symlog, two-hot, KL balancing of categoricals) and
``agent`` (its world model, actor-critic and agent)."""
