"""The thesis's numerical examples that ``mission reproduce`` runs, by name.

Each example module exposes ``KEY`` (its section in results.json) and
``run(ctx: ExampleContext) -> ExampleResult`` (``mission.examples.context``).
"""

from __future__ import annotations

EXAMPLES: dict[str, str] = {
    "wing-rock": "mission.examples.wing_rock",
    "roll-lambda": "mission.examples.roll_lambda",
    "roll-integrator": "mission.examples.roll_integrator",
    "cg-second-order": "mission.examples.cg_second_order",
    "cg-third-order": "mission.examples.cg_third_order",
    "tecs": "mission.examples.tecs",
    "f4-lateral": "mission.examples.f4_lateral",
    "lateral-lpv": "mission.examples.lateral_lpv",
}


def save_figure(fig, path, dpi: int = 110):
    """Lay out ``fig``, write it to ``path`` (a PNG for the report), close it; returns path."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
