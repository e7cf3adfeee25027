import numpy as np
import pytest
import torch

from mibe_lab.state import array_module, check_state


def test_array_module_names_the_owner():
    assert array_module(np.zeros(3)) is np and array_module(np.float64(1.0)) is np
    assert array_module(2.0) is np and array_module(torch.zeros(3)) is torch
    with pytest.raises(TypeError, match="got list"):
        array_module([1.0, 2.0])


def test_check_state_names_the_bad_shape():
    check_state(np.zeros((2, 9)), np.zeros((2, 5, 5)))
    with pytest.raises(ValueError, match=r"robot state has shape \(2, 8\)"):
        check_state(np.zeros((2, 8)), np.zeros((2, 5, 5)))
    with pytest.raises(ValueError, match=r"human state has shape \(2, 5, 4\)"):
        check_state(np.zeros((2, 9)), np.zeros((2, 5, 4)))
    with pytest.raises(ValueError, match="batch sizes differ: robot 2, humans 3"):
        check_state(np.zeros((2, 9)), np.zeros((3, 5, 5)))
