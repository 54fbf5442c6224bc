"""``doe robot export``: a trained policy in a form that runs without torch, and either kind of
policy folder read as one.

An export folder holds ``metadata.json`` (:mod:`robot.metadata`), ``policy.npz`` (numpy
weights for :class:`~robot.numpy_policy.NumpyPolicy`), ``policy.onnx`` (the same network for
onnxruntime and other tools, where the onnx package is installed) and ``runtime/``: the
modules the robot runs (numpy only, Python >= 3.10), so that the folder alone drives a
TurtleBot3 (:mod:`robot.node`).
"""

from __future__ import annotations

import shutil
from importlib import resources
from pathlib import Path

from agent.config import TrainConfig
from navdoe.atomic import atomic_open
from navdoe.errors import InputError
from robot.metadata import METADATA_FILE, PolicyMetadata
from robot.numpy_policy import WEIGHTS_FILE, NumpyPolicy, load_export
from sim import lidar

ONNX_FILE = "policy.onnx"
RUNTIME_DIR = "runtime"
# the modules' paths below the folder that holds the packages (read through importlib.resources:
# the installed package, wherever it lies, or the checkout)
RUNTIME_MODULES = (
    "navdoe/__init__.py",
    "navdoe/atomic.py",
    "navdoe/errors.py",
    "robot/__init__.py",
    "robot/metadata.py",
    "robot/numpy_policy.py",
    "robot/scan.py",
    "robot/frames.py",
    "robot/decision.py",
    "robot/node.py",
    "sim/observation.py",
)
# the robot imports sim.observation alone: the simulator package's __init__ would pull in the rest
RUNTIME_SIM_INIT = '"""The simulator\'s observation module alone, as the robot runs it."""\n'
ONNX_OPSET, ONNX_IR_VERSION = 17, 8


def metadata_from_config(
    config: TrainConfig, layers: tuple[int, ...], source: str | Path
) -> PolicyMetadata:
    """The metadata of a network with layer sizes ``layers`` trained with ``config``."""
    env = config.env
    n = env.lidar.n_beams
    if layers[0] != n + 3:
        raise InputError(
            source,
            "observation",
            f"a network with n_beams + 3 = {n + 3} inputs, the "
            f"layout robot/decision.py builds (got {layers[0]})",
        )
    return PolicyMetadata(
        beam_angles=tuple(lidar.beam_angles(n).tolist()),
        range_min=env.lidar.range_min,
        range_max=env.lidar.range_max,
        goal_distance_max=env.goal_distance_max,
        actions=tuple(env.action_table()),
        v_max=env.robot.v_max,
        w_max=env.robot.w_max,
        control_period=env.dt,
        goal_tolerance=env.goal_radius,
        robot_radius=env.robot.radius,
        layers=layers,
        training={
            "seed": config.seed,
            "scenario": config.scenario.model_dump(mode="json"),
            "env": env.model_dump(mode="json"),
            "reward": config.reward.model_dump(mode="json"),
            "nav": config.nav.model_dump(mode="json"),
        },
    )


def load_policy_folder(path: str | Path) -> tuple[NumpyPolicy, PolicyMetadata]:
    """The policy of a ``doe robot export`` folder, or of a ``doe train --out`` folder (through
    torch, once), as a numpy network and its metadata."""
    path = Path(path)
    if (path / METADATA_FILE).is_file():
        return load_export(path)
    if not ((path / "policy.pt").is_file() or (path.name == "policy.pt" and path.is_file())):
        raise InputError(
            path,
            None,
            "a `doe train --out` folder (policy.pt, config.yaml) or a "
            "`doe robot export` folder (metadata.json, policy.npz)",
        )
    import torch

    from agent.policy import load_policy

    net, config = load_policy(path)
    linear = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    policy = NumpyPolicy([(m.weight.detach().numpy(), m.bias.detach().numpy()) for m in linear])
    return policy, metadata_from_config(config, policy.sizes, path)


def onnx_model(policy: NumpyPolicy):  # -> onnx.ModelProto (onnx is optional)
    """The network as an ONNX graph (Gemm and Relu): input ``observation`` (N, obs_dim) float32,
    output ``q_values`` (N, n_actions)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    nodes, inits, x = [], [], "observation"
    last = len(policy.layers) - 1
    for k, (w, b) in enumerate(policy.layers):
        inits += [
            numpy_helper.from_array(w, f"weight_{k}"),
            numpy_helper.from_array(b, f"bias_{k}"),
        ]
        linear = "q_values" if k == last else f"linear_{k}"
        nodes.append(helper.make_node("Gemm", [x, f"weight_{k}", f"bias_{k}"], [linear], transB=1))
        if k < last:
            x = f"hidden_{k}"
            nodes.append(helper.make_node("Relu", [linear], [x]))
    sizes = policy.sizes
    graph = helper.make_graph(
        nodes,
        "navdoe_q_network",
        [helper.make_tensor_value_info("observation", TensorProto.FLOAT, ["batch", sizes[0]])],
        [helper.make_tensor_value_info("q_values", TensorProto.FLOAT, ["batch", sizes[-1]])],
        inits,
    )
    model = helper.make_model(
        graph, opset_imports=[helper.make_opsetid("", ONNX_OPSET)], producer_name="navdoe"
    )
    model.ir_version = ONNX_IR_VERSION
    onnx.checker.check_model(model)
    return model


def onnx_available() -> bool:
    """Whether the onnx package is installed."""
    try:
        import onnx  # noqa: F401
    except ImportError:
        return False
    return True


def export(policy_path: str | Path, out_dir: str | Path, with_onnx: bool = True) -> list[Path]:
    """Write the export folder for the policy at ``policy_path`` (either kind); returns the files
    written (``policy.onnx`` only with ``with_onnx`` and onnx installed)."""
    policy, meta = load_policy_folder(policy_path)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise InputError("--out", None, f"a folder (got the file {str(out)!r})")
    if out.resolve() == Path(policy_path).resolve():
        raise InputError("--out", None, "a folder other than the policy's")
    written = [out / WEIGHTS_FILE, out / METADATA_FILE]
    policy.save(written[0])
    meta.write(written[1])
    if with_onnx and onnx_available():
        model = onnx_model(policy)
        with atomic_open(out / ONNX_FILE, "wb") as fh:
            fh.write(model.SerializeToString())
        written.append(out / ONNX_FILE)
    written += write_runtime(out / RUNTIME_DIR)
    return written


def write_runtime(folder: Path) -> list[Path]:
    """Copy the modules the robot runs into ``folder`` (replacing an older copy)."""
    written = []
    for rel in RUNTIME_MODULES:
        target = folder / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        package, *parts = rel.split("/")
        source = resources.files(package).joinpath(*parts)
        with atomic_open(target, "wb") as fh, source.open("rb") as src:
            shutil.copyfileobj(src, fh)
        written.append(target)
    sim_init = folder / "sim" / "__init__.py"
    with atomic_open(sim_init, "w", encoding="utf-8") as fh:
        fh.write(RUNTIME_SIM_INIT)
    return [*written, sim_init]
