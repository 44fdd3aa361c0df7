"""`tidem observed import` and `tidem observed check`: a laboratory's export into an observed
index, and what an index holds (curves, repeats and their scatter)."""
from __future__ import annotations

import json
from pathlib import Path



def _import(args) -> int:
    from tidem.io.atomic import atomic_write_text
    from tidem.lab.export import curve_files, import_export, index_text, summary_line
    spec, specimens = import_export(args.import_file)  # every file read and checked before anything is written
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = curve_files(specimens)
    for specimen, file in zip(specimens, files):
        atomic_write_text(out / file, specimen.curve.to_csv(index=False))
    report = [{"source": s.source, "file": f, "sigma_kpa": s.sigma_kpa, "rows": len(s.curve), "changes": s.changes}
              for s, f in zip(specimens, files)]
    atomic_write_text(out / "import_report.json", json.dumps(report, indent=2))
    atomic_write_text(out / "observed.toml", index_text(spec, specimens, files))
    for specimen in specimens:
        print(summary_line(specimen))
    print(f"{len(specimens)} curves; index {out / 'observed.toml'}, the changes in {out / 'import_report.json'}")
    return 0


def _check(args) -> int:
    from tidem.lab.observed import read_observed
    from tidem.lab.repeats import repeat_noise, repeat_scatter
    observed = read_observed(args.index)
    print(f"box {observed.box_length:g} x {observed.box_width:g} m")
    for sigma, frames in sorted(observed.repeats.items()):
        curve = observed.curves[sigma]
        state = observed.specimens.get(sigma, {})
        stated = ", ".join(f"{k} {v:g}" for k, v in state.items())
        print(f"{sigma:g} kPa: {len(frames)} specimen(s), to strain {curve['shear_strain'].iloc[-1]:.4g}, peak "
              f"{curve['shear_stress'].max() / 1e3:.4g} kPa" + (f"; stated {stated}" if stated else ""))
    for sigma, s in repeat_scatter(observed.repeats).items():
        print(f"repeats at {sigma:g} kPa: peaks {', '.join(f'{p / 1e3:.4g}' for p in s['peaks'])} kPa, spread "
              f"{100 * s['peak_spread']:.1f} % of their mean")
    noise = repeat_noise(observed.repeats)
    if noise is not None:
        print(f"the repeats' noise on their mean curves: {noise:.3g} x the peak")
    return 0


def add_observed_parser(sub) -> None:
    """The `observed` subcommands."""
    observed = sub.add_parser("observed", help="measured curves: import a laboratory's export, check an index")
    kinds = observed.add_subparsers(dest="observed_command", metavar="import|check", required=True)
    imp = kinds.add_parser("import", help="a laboratory's export (CSV or text) into an observed index, cleaned")
    imp.add_argument("import_file", metavar="IMPORT.toml",
                     help="how the export reads: the box, its columns and units, the specimens' files")
    imp.add_argument("--out", required=True, help="folder for observed.toml, its CSVs and import_report.json")
    imp.set_defaults(func=_import)
    check = kinds.add_parser("check", help="read an observed index and say what it holds")
    check.add_argument("index", metavar="OBS.toml", help="an observed index")
    check.set_defaults(func=_check)
