"""The activation names of a policy config and their torch classes, in one place."""

from pathlib import Path
from typing import get_args

import pytest
from torch import nn

from hybrid_env.errors import TrainingConfigError
from hybrid_env.training.activations import ActivationName, activation_class
from hybrid_env.training.config import load_config

CONFIG = Path(__file__).resolve().parents[3] / "configs" / "train" / "ppo_options.yaml"


def test_every_accepted_name_is_a_torch_activation() -> None:
    assert get_args(ActivationName) == ("tanh", "relu")
    assert activation_class("tanh") is nn.Tanh and activation_class("relu") is nn.ReLU


def test_a_config_takes_exactly_those_names() -> None:
    config = load_config(CONFIG, {"policy": {"net_arch": [8], "activation_fn": "relu"}})
    assert activation_class(config.policy["activation_fn"]) is nn.ReLU
    with pytest.raises(TrainingConfigError) as raised:
        load_config(CONFIG, {"policy": {"activation_fn": "sigmoid"}})
    assert str(raised.value) == (
        f"{CONFIG}: field 'policy.activation_fn' is 'sigmoid'; accepted: tanh, relu"
    )
