"""The modal stage's commands of ``flapwing``: ``mesh`` and ``modes`` (the parser is :mod:`rom.cli`).

Every command validates its input before any long computation and exits with status 2 and a
one-line ``flapwing: error: ...`` message on bad input. With ``--json`` a command prints exactly
one JSON object on stdout; logs go to stderr.
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

import numpy as np

from .material import PAPER_WING

log = logging.getLogger("flapwing")



def _number(text: str, positive: bool) -> float:
    what = "a positive finite number" if positive else "a finite number"
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None
    if not np.isfinite(v) or (positive and v <= 0):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def positive(text: str) -> float:
    return _number(text, positive=True)


def finite(text: str) -> float:
    return _number(text, positive=False)


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _default_size(outline) -> float:
    """Mean chord / 5 [m]: converged frequencies to < 0.05 % with Argyris (VALIDATION.md)."""
    return 0.2 * outline.area / float(np.ptp(outline.points[:, 1]))


def _cmd_mesh(args) -> dict:
    from .meshing import mesh_planform
    from .outline import rectangle_outline
    from .outline_io import read_outline

    if args.kind == "rectangle":
        if args.span is None or args.chord is None:
            raise ValueError("mesh rectangle needs --span and --chord [m]")
        outline = rectangle_outline(args.span, args.chord)
    else:
        if args.points is None:
            raise ValueError("mesh outline needs a POINTS file (CSV or JSON of (x, y) in metres)")
        outline = read_outline(args.points)
    size = args.size if args.size is not None else _default_size(outline)
    mesh = mesh_planform(outline, size, args.output)
    n_tri = sum(len(b.data) for b in mesh.cells if b.type == "triangle")
    return {"file": str(args.output), "n_nodes": int(len(mesh.points)), "n_triangles": int(n_tri),
            "element_size_m": size}


def _read_field(path: str | None, where: str, name: str):
    from .material import ElementField, NodalField

    if path is None:
        return None
    try:
        values = np.load(path) if path.endswith(".npy") else np.loadtxt(path, delimiter=",", ndmin=1)
    except (OSError, ValueError) as exc:
        raise ValueError(f"cannot read the {name} field {path!r}: {exc}") from None
    return (NodalField if where == "node" else ElementField)(np.asarray(values).reshape(-1))


def modal_model(args):
    """Read the mesh and material from ``args``, then solve (all checks first)."""
    from . import PlateMaterial, plate_modes, read_mesh

    thickness = _read_field(args.thickness_field, args.field_at, "thickness") or args.thickness
    density = _read_field(args.density_field, args.field_at, "density") or args.density
    material = PlateMaterial(youngs_modulus=args.modulus, poisson_ratio=args.poisson,
                             density=density, thickness=thickness)
    if args.clamp_segment is not None:
        x0, y0, x1, y1 = args.clamp_segment
        leading_edge = ((x0, y0), (x1, y1))
    else:
        leading_edge = args.leading_edge
    mesh = read_mesh(args.mesh, leading_edge=leading_edge)
    return plate_modes(mesh, material, n_modes=args.modes, element=args.element)


def write_outputs(model, npz: str | None, vtu: str | None, png: str | None) -> dict:
    from .export import plot_modes, write_vtu
    from .model import save

    files = {}
    if npz:
        files["file"] = save(model, npz)
    if vtu:
        files["vtu"] = write_vtu(model, vtu)
    if png:
        files["png"] = plot_modes(model, png)
    return files


def _cmd_modes(args) -> dict:
    for p in (args.output, args.vtu, args.png):
        if p:
            Path(p).resolve().parent.mkdir(parents=True, exist_ok=True)
    model = modal_model(args)
    return {**model.summary(), **write_outputs(model, args.output, args.vtu, args.png)}


def add_material_options(p: argparse.ArgumentParser, defaults: dict | None) -> None:
    d = defaults or {}
    req = defaults is None
    p.add_argument("--modulus", type=positive, required=req, default=d.get("modulus"),
                   help="Young's modulus E [Pa]" + ("" if req else f" (default {d.get('modulus'):g})"))
    p.add_argument("--poisson", type=finite, default=d.get("poisson", 0.3),
                   help="Poisson's ratio nu in (-1, 0.5) (default 0.3)")
    p.add_argument("--density", type=positive, default=d.get("density"),
                   help="density rho [kg/m^3]" + ("" if req else f" (default {d.get('density'):g})"))
    p.add_argument("--thickness", type=positive, default=d.get("thickness"),
                   help="thickness h [m]" + ("" if req else f" (default {d.get('thickness'):g})"))
    p.add_argument("--thickness-field", metavar="FILE",
                   help="thickness per node or element [m] (.npy, or text/CSV with one value per entry)")
    p.add_argument("--density-field", metavar="FILE", help="density per node or element [kg/m^3]")
    p.add_argument("--field-at", choices=("node", "element"), default="node",
                   help="where the field files' values sit (default node)")
    p.add_argument("--modes", type=positive_int, default=6, help="number of modes (default 6)")
    p.add_argument("--element", choices=("argyris", "morley"), default="argyris",
                   help="plate element (default argyris; see VALIDATION.md)")
    p.add_argument("--leading-edge", default="leading_edge", metavar="NAME",
                   help="name of the clamped boundary group in the mesh file (default leading_edge)")
    p.add_argument("--clamp-segment", type=finite, nargs=4, metavar=("X0", "Y0", "X1", "Y1"),
                   help="clamp every boundary edge on this segment [m] instead of a named group")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")


def add_commands(sub) -> None:
    """Register ``mesh`` and ``modes`` on an argparse sub-parser set (see :mod:`rom.cli`)."""
    pm = sub.add_parser("mesh", help="mesh a wing planform with gmsh (leading edge named 'leading_edge')")
    pm.add_argument("kind", choices=("rectangle", "outline"))
    pm.add_argument("points", nargs="?", help="outline file (CSV x,y[,leading_edge] or JSON) [m]")
    pm.add_argument("--span", type=positive, help="rectangle span L [m]")
    pm.add_argument("--chord", type=positive, help="rectangle chord c [m]")
    pm.add_argument("--size", type=positive, help="target element size [m] (default mean chord / 5)")
    pm.add_argument("-o", "--output", required=True, help="mesh file to write (.msh, .vtu, ...)")
    pm.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pm.set_defaults(func=_cmd_mesh)

    pd = sub.add_parser("modes", help="clamped-leading-edge plate modes of a planar triangle mesh")
    pd.add_argument("mesh", help="mesh file meshio reads (.msh, .vtu, .inp, ...), metres, planar")
    add_material_options(pd, None)
    pd.add_argument("-o", "--output", required=True, help="modal model file to write (.npz)")
    pd.add_argument("--vtu", help="also write the mode shapes to this VTU file (ParaView)")
    pd.add_argument("--png", help="also plot the mode shapes to this PNG file")
    pd.set_defaults(func=_cmd_modes)


def check_material_arguments(parser: argparse.ArgumentParser, args) -> None:
    """Thickness and density must each come as a number or a field file."""
    if args.thickness is None and args.thickness_field is None:
        parser.error("give --thickness [m] or --thickness-field FILE")
    if args.density is None and args.density_field is None:
        parser.error("give --density [kg/m^3] or --density-field FILE")
