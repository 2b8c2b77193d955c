"""Every tensor the solver creates is created on the device of its input: a solve runs under
a torch function mode that records each factory call (zeros, ones, full, empty, arange,
linspace, eye, rand, randn, tensor) made from the solver's modules without ``device=``."""

import traceback

import torch

from geodesic_transfer.benchmarks import geodesic as geodesic_bench
from geodesic_transfer.geodesics.bvp import SolverSettings, solve_geodesic
from geodesic_transfer.robot import load_robot

FACTORIES = {
    torch.zeros,
    torch.ones,
    torch.full,
    torch.empty,
    torch.arange,
    torch.linspace,
    torch.eye,
    torch.rand,
    torch.randn,
    torch.tensor,
}
SOLVER_MODULES = tuple(f"geodesics/{name}.py" for name in ("bvp", "constraints", "energy", "lbfgs", "restoration"))


class DevicelessFactories(torch.overrides.TorchFunctionMode):
    """Records (module:line, factory) of factory calls without ``device=`` made directly from
    the solver's modules."""

    def __init__(self):
        super().__init__()
        self.calls: list[str] = []
        self.seen = 0

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in FACTORIES:
            caller = traceback.extract_stack(limit=3)[-2]  # the frame that called the factory
            path = caller.filename.replace("\\", "/")
            if any(path.endswith(m) for m in SOLVER_MODULES):
                self.seen += 1
                if "device" not in kwargs:
                    self.calls.append(
                        f"{path.rsplit('/', 2)[-2]}/{path.rsplit('/', 1)[-1]}:{caller.lineno} {func.__name__}"
                    )
        return func(*args, **kwargs)


def test_the_solver_creates_no_tensor_without_a_device():
    arm = load_robot("armar6", "right")
    q0, q1, centers = geodesic_bench.problems(arm, 1)
    metric = geodesic_bench.metric_for(arm, centers[0])
    mode = DevicelessFactories()
    with mode:
        solution = solve_geodesic(metric, q0, q1, SolverSettings(max_iterations=30))
    assert mode.seen > 30  # the mode saw the solver's factory calls
    assert mode.calls == []
    assert solution.spline.control_points.device == q0.device and solution.certified.device == q0.device
