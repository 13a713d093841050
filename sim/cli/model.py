"""``heeltoe model ROBOT --sole circular|clothoid --out model.xml``: write the MuJoCo model.

Builds the robot's MuJoCo model (``sim.mjmodel.build_spec``) with the robot's default sole of
the chosen kind, adds a ``half_sitting`` keyframe (the standing posture, soles on the
floor), and writes it as MJCF with every mesh beside it in ``<out stem>_meshes/`` (the URDF's
visual and collision meshes copied, the sole meshes written as OBJ), so that
``python -m mujoco.viewer --mjcf model.xml`` opens it. Press the keyframe button (or load key
0) in the viewer to stand the robot up.
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import mujoco
import numpy as np

import models
from planner.errors import HeeltoeError
from sim.sole_mesh import SoleMesh

SOLE_KINDS = ("circular", "clothoid")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "model",
        help="write a robot's MuJoCo model (MJCF + meshes) with curved soles",
        description="Write the MuJoCo model of a robot with the chosen sole profile as MJCF.",
    )
    p.add_argument("robot", help=f"robot name ({', '.join(models.list_robots())})")
    p.add_argument("--sole", choices=SOLE_KINDS, default="clothoid", help="sole profile kind")
    p.add_argument("--out", default="model.xml", metavar="MODEL.xml", help="MJCF file to write")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    robot = models.get_robot(args.robot)
    out = write_model(robot, args.sole, Path(args.out))
    m = mujoco.MjModel.from_xml_path(str(out))
    print(
        f"wrote {out} ({robot.name}, {args.sole} sole): nq {m.nq}, nv {m.nv}, nu {m.nu}, "
        f"{m.nmesh} meshes in {out.stem}_meshes/, mass {m.body_subtreemass[0]:.2f} kg"
    )
    return 0


def write_model(robot: models.RobotDescription, sole_kind: str, out: Path) -> Path:
    """Write ``robot``'s MuJoCo model with its default ``sole_kind`` sole to ``out`` (MJCF)."""
    from sim.convert import JointMap
    from sim.mjmodel import build_spec

    if out.suffix.lower() != ".xml":
        raise HeeltoeError(f"--out {out}: must be an .xml file")
    if not out.parent.is_dir():
        raise HeeltoeError(f"--out {out}: directory {out.parent} does not exist")
    sole = robot.default_sole(sole_kind)
    spec = build_spec(robot, sole)
    model = spec.compile()
    pm = models.build_pinocchio(robot)
    q0 = models.reference_configuration(robot, pm)
    qpos, _ = JointMap(model, pm).pin_to_mj(q0, np.zeros(pm.nv))
    spec.add_key(name="half_sitting", qpos=qpos.tolist())

    mesh_dir = out.parent / f"{out.stem}_meshes"
    mesh_dir.mkdir(exist_ok=True)
    used: set[str] = set()
    copied: dict[Path, str] = {}  # source file -> name in mesh_dir (visual and collision share)
    for mesh in spec.meshes:
        if mesh.file:
            src = Path(mesh.file)
            if src not in copied:
                copied[src] = _unique(f"{src.parent.name}_{src.name}", used)
                shutil.copyfile(src, mesh_dir / copied[src])
            name = copied[src]
        else:
            verts = np.asarray(mesh.uservert, dtype=float).reshape(-1, 3)
            faces = np.asarray(mesh.userface, dtype=np.int64).reshape(-1, 3)
            name = _unique(f"{mesh.name}.obj", used)
            SoleMesh(verts, faces, np.zeros((0, 2)), np.zeros(0)).write_obj(mesh_dir / name)
            mesh.uservert = []
            mesh.userface = []
        mesh.file = name
    abs_dir = str(mesh_dir.resolve())
    spec.meshdir = abs_dir
    xml = spec.to_xml()  # compiles, so the meshes must be found
    attr = f'meshdir="{abs_dir}"'
    if attr not in xml:
        raise HeeltoeError(f"{out}: MJCF writer did not record the mesh directory")
    out.write_text(xml.replace(attr, f'meshdir="{mesh_dir.name}"'))  # relative to the file
    return out


def _unique(name: str, used: set[str]) -> str:
    base, k = name, 1
    while name in used:
        stem, dot, ext = base.rpartition(".")
        name = f"{stem}_{k}.{ext}" if dot else f"{base}_{k}"
        k += 1
    used.add(name)
    return name
