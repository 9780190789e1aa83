"""docs/parameters.md, generated from the parameter schemas (`markdown_table`).

    python -m warpgel.commands._params_doc > docs/parameters.md

tests/test_docs.py checks that the file is in sync with the code.
"""

from __future__ import annotations

import sys

HEAD = """# Parameters

Generated from the parameter schemas (`warpgel/params.py`) by
`python -m warpgel.commands._params_doc > docs/parameters.md`; do not edit by hand (a test
checks it is in sync). Every parameter is declared once: its name is the Python keyword and
the TOML key (`--config`, `[stage.params]` of a pipeline), its flag the command-line option
(`warpgel generate vem|bd --help`, `warpgel shear|compress --help` print the same help).
SI units. "none" means "not given" (the meaning says what is used then). Old names (marked
"old") still work for one release and warn. Thesis symbols: docs/glossary.md.
"""


def page() -> str:
    from ..params import markdown_table
    from ..pipeline.recorders import RecorderTable
    from ..pipeline.stages import BondTable, RelaxTable
    from ..protocols.coagulation import CoagulationParams
    from ..protocols.compression import CompressionParams
    from ..protocols.shear import ShearParams
    from ..protocols.void_expansion import VEMParams
    from ..protocols.void_expansion.params import RelaxFlags

    parts = [
        HEAD,
        "## Void expansion (`warpgel generate vem`, `VoidExpansion`, pipeline stage `vem`)\n",
        "Thesis Table 6.1 / 7.1 defaults. `--seed` and `--device` are the common options of every "
        "command (seed: an integer in [0, 2**31 - 2]).\n",
        markdown_table(VEMParams),
        "\n### Growth relaxation options (`--relax-*`, keys of the `relax` table)\n",
        "Merged into the `relax` table; any other `Relax` option (warpgel/protocols/relax.py) and "
        "`steps_per_q` (fixed cycles scaled with the growth increment) are config keys. "
        '`relax = "thesis"` (or `--preset thesis`) is the thesis rule of presets/vem_thesis.toml.\n',
        markdown_table(RelaxFlags),
        "\n## Brownian coagulation (`warpgel generate bd`, `BrownianCoagulation`, pipeline stage `bd`)\n",
        "Thesis Table 3.2 defaults. `--preset thesis`: the thesis recipe (presets/bd_thesis.toml).\n",
        markdown_table(CoagulationParams),
        "\n## Oscillatory shear (`warpgel shear`, `OscillatoryShear`, pipeline stage `shear`)\n",
        "Thesis Table 8.1 and sec. 8.2.5 defaults (docs/mechanics.md). `input` and `box` are the "
        "positional IN and `--box LX LY LZ`; `--preset thesis` (presets/shear_thesis.toml) turns "
        "the preparation of sec. 8.2.2 on.\n",
        markdown_table(ShearParams),
        "\n## Uniaxial compression (`warpgel compress`, `UniaxialCompression`, pipeline stage `compress`)\n",
        "The same input, preparation and contact model as the shear test.\n",
        markdown_table(CompressionParams),
        "\n## Pipeline stages (`warpgel run`)\n",
        "### `relax` stage (unset: the ContactModel / Simulation / Relax defaults)\n",
        markdown_table(RelaxTable),
        "\n### `bond` stage\n",
        markdown_table(BondTable),
        "\n### `[[stage.recorder]]` tables (series, snapshots, rerun)\n",
        markdown_table(RecorderTable),
        "\nThe `analyze` stage takes `methods` and the fields of `warpgel.analysis.report.Options`.\n",
    ]
    return "\n".join(parts)


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(page())
