"""``ilead kinematics``: the lead's handle pose, manipulability and encoder uncertainty.

A readable demo of thesis §2.3 and §3.4: forward kinematics of Table 2.4 ((2.7)–(2.9)),
the measure of manipulability (3.46) and the handle position's 1-σ from the MAE2-A2
encoders' quantisation (``J_v Σ_θ J_vᵀ``).
"""

from __future__ import annotations

import typer

_DEFAULT_JOINTS = "0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8"
MAX_REVOLUTE_RAD = 4 * 3.141592653589793
"""Largest |angle| of a revolute joint (two turns either way; beyond it cos/sin of a huge
float carry no information, e.g. 1e20 rad)."""
MAX_PRISMATIC_M = 10.0
"""Largest |travel| of a prismatic joint, m."""


def _check_range(values: list[float], chain: object) -> None:
    from intelligent_lead.errors import InvalidInputError
    from intelligent_lead.kinematics.dh import JointType

    links = getattr(chain, "links", ())
    for k, (v, link) in enumerate(zip(values, links, strict=False), start=1):
        prismatic = link.joint_type is JointType.PRISMATIC
        limit, unit = (MAX_PRISMATIC_M, "m") if prismatic else (MAX_REVOLUTE_RAD, "rad")
        if not abs(v) <= limit:
            raise InvalidInputError(
                f"--joints: joint {k} = {v:g} {unit} is beyond ±{limit:g} {unit}"
            )


def _parse_joints(text: str, n: int) -> list[float]:
    from intelligent_lead.cli.typed import parse_numbers

    return list(parse_numbers(text, n, "--joints", "rad"))


def kinematics(
    joints: str = typer.Option(
        _DEFAULT_JOINTS, "--joints", help="Eight joint angles in rad, comma-separated."
    ),
    modified: bool = typer.Option(
        False, "--modified", help="Read Table 2.4 as modified (Craig) D-H instead of standard."
    ),
) -> None:
    """Print the lead's handle pose, manipulability and encoder-quantisation 1-σ."""
    import math

    import numpy as np

    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.kinematics.dh import (
        DHConvention,
        forward_kinematics,
        geometric_jacobian,
        manipulability,
        pose_to_position_euler,
    )
    from intelligent_lead.kinematics.encoder import (
        MAE2_A2,
        handle_position_covariance,
        quantisation_std,
    )
    from intelligent_lead.kinematics.lead_arm import THESIS_LEAD, THESIS_LEAD_MODIFIED

    chain = THESIS_LEAD_MODIFIED if modified else THESIS_LEAD
    try:
        values = _parse_joints(joints, chain.n_joints)
        _check_range(values, chain)
        q = np.array(values)
        pose = forward_kinematics(chain, q)
        position, rpy = pose_to_position_euler(pose)
        jac = geometric_jacobian(chain, q)
        mom = manipulability(jac)
        mom_position = manipulability(jac[:3])
        sigma_theta = quantisation_std(MAE2_A2)
        cov = handle_position_covariance(chain, q, sigma_theta)
    except IntelligentLeadError as exc:
        from intelligent_lead.cli.guard import one_line

        typer.echo(f"error: {one_line(exc)}", err=True)
        raise typer.Exit(code=2) from exc

    name = "modified (Craig)" if chain.convention is DHConvention.MODIFIED else "standard (Fu)"
    sigma = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    worst = math.sqrt(max(float(np.max(np.linalg.eigvalsh(cov))), 0.0))
    typer.echo(f"Intelligent Lead, thesis Table 2.4, {name} D-H, frame lead_base → lead_sensor")
    typer.echo("joints (rad):  " + "  ".join(f"{v:+.4f}" for v in q))
    typer.echo("joints (deg):  " + "  ".join(f"{math.degrees(v):+.2f}" for v in q))
    typer.echo(
        "handle position:  "
        + "  ".join(
            f"{a} = {v:+.6f} m ({v * 1000:+.3f} mm)" for a, v in zip("xyz", position, strict=True)
        )
    )
    typer.echo(
        "handle attitude:  "
        + "  ".join(
            f"{a} = {math.degrees(v):+.3f}°"
            for a, v in zip(("roll", "pitch", "yaw"), rpy + 0.0, strict=True)
        )
    )
    typer.echo(f"manipulability √det(J Jᵀ) (3.46): 6×{chain.n_joints} = {mom:.6e}, "
               f"position 3×{chain.n_joints} = {mom_position:.6e}")  # fmt: skip
    typer.echo(
        f"encoder quantisation: {MAE2_A2.counts_per_rev} counts/rev, σθ = step/√12 = "
        f"{math.degrees(sigma_theta):.4f}° per joint"
    )
    typer.echo(
        "handle position 1-σ:  "
        + "  ".join(f"{a} = {v * 1000:.3f} mm" for a, v in zip("xyz", sigma, strict=True))
        + f"  (largest axis {worst * 1000:.3f} mm)"
    )


def register(app: typer.Typer) -> None:
    """Add ``kinematics`` to the ``ilead`` application."""
    app.command("kinematics")(kinematics)
