"""The range of every numeric config field, from its name: checked with the types, at parse time.

A field's name says what it is, and so what values mean something: a size, layer count, batch or
horizon is a whole number of at least 1 (and at most a bound that keeps one update in memory);
a step or update count may be 0; a learning rate, epsilon, std or clip is positive; a weight,
scale, free-nats or noise level is non-negative; a discount, lambda, rate or mix is a fraction.
Every bound is finite, and a value above it is told what it would cost (``WHY_HIGH``).
``bounds(name)`` gives (low, high, low_open) or None; ``tests/agents/test_kit_config.py`` checks
that every numeric field of every zoo config has one, so a new field cannot go unchecked.
"""

from __future__ import annotations

MAX_WIDTH = 16_384  # units of one layer: a 16k x 16k float32 matrix is already 1 GiB
MAX_LAYERS = 64
MAX_BATCH = 4_096  # sequences per batch
MAX_LENGTH = 1_000  # steps per sequence or imagined trajectory
MAX_STEPS = 10**9  # env steps, replay entries
MAX_UPDATES = 10**6  # the paper's 1M-step protocol makes 100k
MAX_WEIGHT = 1e6  # loss weights and scales: TIA's largest (20,000) is 50 times below
MAX_NOISE = 100.0  # a std on actions in [-1, 1] (or nats): far beyond, every action is a coin flip

# Exact names first (their meaning is not in a suffix), then suffixes, first match wins.
EXACT: dict[str, tuple[float, float, bool]] = {
    "seed": (0, 2**32 - 1, False),
    "batch_size": (1, MAX_BATCH, False),
    "sequence_length": (1, MAX_LENGTH, False),
    "imagination_horizon": (1, MAX_LENGTH, False),
    "n_steps": (1, MAX_STEPS, False),
    "n_epochs": (1, 10_000, False),
    "train_every": (1, MAX_STEPS, False),
    "train_freq": (1, MAX_STEPS, False),
    "gradient_steps": (1, 10_000, False),
    "train_steps": (0, 100_000, False),
    "prefill": (0, MAX_STEPS, False),
    "learning_starts": (0, MAX_STEPS, False),
    "replay_capacity": (1, MAX_STEPS, False),
    "buffer_size": (1, MAX_STEPS, False),
    "cnn_depth": (1, 1_024, False),
    "net_arch": (1, MAX_WIDTH, False),
    "stochastic_groups": (1, 1_024, False),
    "stochastic_classes": (1, 1_024, False),
    "discount": (0, 1, True),
    "gamma": (0, 1, True),
    "adam_eps": (0, 1, True),
    "grad_clip": (0, MAX_WEIGHT, True),
    "noise_decoder_width": (0, 16, True),
    "actor_init_std": (0, MAX_NOISE, True),
    "actor_mean_scale": (0, MAX_NOISE, True),
}
SUFFIXES: tuple[tuple[str, tuple[float, float, bool]], ...] = (
    ("_size", (1, MAX_WIDTH, False)),
    ("_layers", (1, MAX_LAYERS, False)),
    ("_depth", (1, MAX_LAYERS, False)),
    ("_iterations", (0, 10_000, False)),
    ("_updates", (0, MAX_UPDATES, False)),
    ("_steps", (1, 10_000, False)),
    ("_lr", (0, 1, True)),
    ("learning_rate", (0, 1, True)),
    ("_lr_scale", (0, MAX_WEIGHT, True)),
    ("_std", (0, MAX_NOISE, True)),
    ("_grad_clip", (0, MAX_WEIGHT, True)),
    ("_adam_eps", (0, 1, True)),
    ("_weight", (0, MAX_WEIGHT, False)),
    ("_weights", (0, MAX_WEIGHT, False)),
    ("_channels", (1, MAX_WIDTH, False)),
    ("_scale", (0, MAX_WEIGHT, False)),
    ("free_nats", (0, MAX_NOISE, False)),
    ("free_nats_noise", (0, MAX_NOISE, False)),
    ("_noise", (0, MAX_NOISE, False)),
    ("_coef", (0, MAX_WEIGHT, False)),
    ("_regularizer", (0, MAX_WEIGHT, False)),
    ("_lambda", (0, 1, False)),
    ("_rate", (0, 1, False)),
    ("_balance", (0, 1, False)),
    ("unimix", (0, 1, False)),
    ("tau", (0, 1, False)),
)


def bounds(name: str) -> tuple[float, float, bool] | None:
    """(low, high, low_open) of a numeric field named ``name``, or None when its name says nothing."""
    if name in EXACT:
        return EXACT[name]
    for suffix, bound in SUFFIXES:
        if name.endswith(suffix) or name == suffix.lstrip("_"):
            return bound
    return None


def check_range(owner: str, name: str, value: object) -> None:
    """ValueError naming the field and its range when ``value`` (a number, or each number of a
    tuple) is outside it; None and non-numbers pass."""
    if isinstance(value, tuple):
        for item in value:
            check_range(owner, name, item)
        return
    bound = bounds(name)
    if bound is None or value is None or isinstance(value, bool) or not isinstance(value, int | float):
        return
    low, high, low_open = bound
    if (value <= low if low_open else value < low) or value > high:
        left = "(" if low_open else "["
        why = f" ({WHY_HIGH[high]})" if value > high and high in WHY_HIGH else ""
        raise ValueError(f"{owner}.{name} must be in {left}{low:g}, {high:g}], got {value!r}{why}")


# What a value above each upper bound would cost, named in the error.
WHY_HIGH = {
    MAX_WIDTH: "one layer of that width holds a width x width float32 matrix: 1 GiB at 16384",
    MAX_LAYERS: "every layer adds its activations to each update's memory",
    MAX_BATCH: "an update holds batch x sequence frames and their activations",
    MAX_LENGTH: "an update holds batch x sequence frames and their activations",
    MAX_STEPS: "beyond any budget this package runs",
    MAX_UPDATES: "ten times the updates of the paper's whole protocol, before the first evaluation",
    10_000: "each of them is an optimiser step or more per call: hours of CPU before the next evaluation",
    100_000: "updates per burst, each seconds long at paper size: days before the next evaluation",
    1_024: "the latent (groups x classes) or the conv widths grow with it, and with them each update's memory",
    2**32 - 1: "numpy's seed range",
    16: "sixteen times the decoder's channels, and its memory per update",
    MAX_WEIGHT: "50 times the largest weight any of the papers uses: more likely a typo than a setting",
    MAX_NOISE: "far beyond the papers' stds (at most 5) and free nats (3): actions or latents become pure chance",
}
