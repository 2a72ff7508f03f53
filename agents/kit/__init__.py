"""The world-model kit every world-model agent is built on.

- ``config``: the config layers (training loop, the kit's Gaussian model) and presets;
- ``world_model``: the world-model skeleton (encoder, latent parts, decoders, heads, the loss);
- ``agent``: the agent loop (prefill, act, train bursts, predict, save/load);
- ``imagination``: Dreamer v1's actor-critic on imagined trajectories;
- ``rssm``, ``networks``, ``losses``: the parts and the loss functions;
- ``replay``, ``device_replay``: the sequence replay (host or device memory);
- ``fields``: typed config fields and ``--set`` parsing.

The kit imports no agent; agents import the kit and never each other.
"""
