"""The ``device`` settings: where the network trains and where the student's forward runs."""

import numpy as np
import pytest
import torch

import primer_env
from primer_il.device import describe, resolve_device
from primer_il.inference import InferencePolicy
from primer_il.policy import StudentPolicy

GPU = torch.cuda.is_available()


def test_auto_takes_a_gpu_when_torch_sees_one_and_the_cpu_otherwise():
    assert resolve_device("auto").type == ("cuda" if GPU else "cpu")
    assert resolve_device("cpu").type == "cpu" and describe(torch.device("cpu")) == "cpu"


def test_a_bad_device_is_named():
    with pytest.raises(ValueError, match=r"device must be one of \('auto', 'cpu', 'cuda'\), got 'tpu'"):
        resolve_device("tpu")


@pytest.mark.skipif(GPU, reason="this machine has a GPU")
def test_cuda_without_a_gpu_says_so_at_once():
    with pytest.raises(ValueError, match="device=cuda, but torch sees no GPU"):
        resolve_device("cuda")
    with pytest.raises(ValueError, match=r"planner\.device=cuda"):
        resolve_device("cuda", "planner.device")


@pytest.mark.skipif(not GPU, reason="needs a GPU")
def test_on_a_gpu_the_fp32_forward_gives_the_cpus_candidates():
    torch.manual_seed(0)
    policy = StudentPolicy().eval()
    obs, _ = primer_env.parallel_env(num_drones=3, num_obstacles=2).reset(seed=0)
    cpu = InferencePolicy(policy, "fp32", mirror=True)(list(obs.values()))
    gpu = InferencePolicy(policy, "fp32", mirror=True, device="cuda")(list(obs.values()))
    np.testing.assert_allclose(gpu, cpu, atol=1e-5)
    with pytest.raises(ValueError, match="precision=int8 runs on the CPU only"):
        InferencePolicy(policy, "int8", device="cuda")


def test_training_on_a_gpu_leaves_the_student_on_the_cpu():
    torch.manual_seed(0)
    policy = StudentPolicy().to(resolve_device("auto"))
    net = InferencePolicy(policy, "int8")
    assert next(net.policy.parameters()).device.type == "cpu"
