"""The activation functions a training config's policy may name (``policy.activation_fn``).

The config's schema (:mod:`~hybrid_env.training.config`) takes the names; the run
(:mod:`~hybrid_env.training.session`) turns one into its ``torch.nn`` class, importing torch
only then, so that loading a config stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from torch import nn

ActivationName = Literal["tanh", "relu"]
"""The names ``policy.activation_fn`` accepts."""


def activation_class(name: ActivationName) -> type[nn.Module]:
    """The ``torch.nn`` module class named ``name``: ``nn.Tanh`` or ``nn.ReLU``."""
    from torch import nn

    classes: dict[ActivationName, type[nn.Module]] = {"tanh": nn.Tanh, "relu": nn.ReLU}
    return classes[name]
