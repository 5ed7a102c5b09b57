"""Readable tables of design and budget reports (rich)."""

from __future__ import annotations

import sys

from rich.console import Console
from rich.table import Table

from slsim.design.report import Budget, Design


def _fmt(value, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _console() -> Console:
    # Pipes and CI logs get a fixed width wide enough for one line per row.
    return Console(width=None if sys.stdout.isatty() else 112)


def _verdict(ok) -> str:
    return "" if ok is None else ("[green]ok[/]" if ok else "[red]fails[/]")


def design_table(d: Design, console: Console | None = None) -> None:
    console = console or _console()
    t = Table(title=f"Design: {d.scene}", title_justify="left")
    for col in ("quantity", "value", "unit", "source", "check"):
        t.add_column(col)
    inf_contrast = d.contrast_ratio is None and d.sun_rate_e_per_s == 0
    rows = [
        ("slant range r", d.slant_range_m, "m", "scene", None),
        ("ground distance r sin(theta)", d.ground_distance_m, "m", "seed 000 Eq. 9", None),
        ("mount height r cos(theta)", d.mount_height_m, "m", "geometry", None),
        ("focal length", d.focal_length_px, "px", "f / pixel pitch", None),
        ("pixel footprint S(r)", d.pixel_footprint_m2 * 1e6, "mm^2", "seed 000 Eq. 5", None),
        ("range resolution dr / px", d.range_resolution_m_per_px * 1e3, "mm/px", "seed 000 Eq. 7", None),
        ("height resolution dh / px", d.height_resolution_m_per_px * 1e3, "mm/px", "seed 000 Eq. 8", None),
        ("min obstacle height dh", d.min_obstacle_height_m, "m", "scene", None),
        ("min disparity dd", d.min_disparity_px, "px", "seed 000 Eq. 8", None),
        ("beams required / available", f"{_fmt(d.beams_required)} / {d.beams_available}", "",
         "seed 000 Eq. 9", d.beams_ok),
        ("dot spacing vs dd", d.dot_spacing_px, "px", "seed 000 Eq. 10", d.dot_spacing_ok),
        ("stop distance d_stop", d.stop_distance_m, "m", "seed 000 Eq. 6", d.stop_distance_ok),
        ("laser pixel rate", d.laser_rate_e_per_s, "e-/s", "seed 000 Eq. 2", None),
        ("Sun pixel rate", d.sun_rate_e_per_s, "e-/s", "seed 000 Eq. 3", None),
        ("contrast (L_laser + L_sun) / L_sun", "inf (no Sun)" if inf_contrast else d.contrast_ratio,
         f"T = {_fmt(d.contrast_threshold)}", "seed 000 Eq. 1", d.contrast_ok),
    ]
    th = d.thermal
    rows += [
        ("baseline at operating temp.", th["baseline_at_operating_m"] * 1e3,
         f"mm at {th['operating_temperature_c']:g} C", "seed 001 Fig. 3", None),
        ("perceived distance (thermal)", th["perceived_distance_m"] * 1e3,
         f"mm (true {th['true_distance_m'] * 1e3:.4g})", "seed 001 Fig. 3", None),
        ("range error, laser drift", th["wavelength_range_error_m"] * 1e3,
         f"mm for {th['wavelength_uncertainty_nm']:g} nm", "seed 001 Table 2", None),
    ]
    for name, value, unit, src, ok in rows:
        t.add_row(name, _fmt(value), unit, src, _verdict(ok))
    console.print(t)


def budget_table(b: Budget, console: Console | None = None) -> None:
    console = console or _console()
    t = Table(title=f"Budget: {b.scene} (centre dot pixel, {b.camera_range_m * 1e3:.4g} mm from the camera)",
              title_justify="left")
    for col in ("quantity", "value", "unit", "source"):
        t.add_column(col)
    rows = [("Sun irradiance (spectrum)", b.sun_irradiance_w_per_m2, "W/m^2", "seed 001 Eq. 3")]
    for pos, value in (b.sun_irradiance_stefan_boltzmann_w_per_m2 or {}).items():
        rows.append((f"Sun irradiance, Stefan-Boltzmann ({pos.replace('_', ' ')})", value, "W/m^2",
                     "seed 001 Eq. 1-3"))
    for p in b.projectors:
        state = "on" if p.enabled else "off"
        rows.append((f"laser '{p.name}' ({state}), {p.beam_count} beams: peak irradiance",
                     p.peak_irradiance_w_per_m2, "W/m^2", "seed 001 Sec II"))
    rows.append(("LED bank irradiance", b.led_irradiance_w_per_m2, "W/m^2", "seed 001 Sec II"))
    for src, rate in b.electron_rate_e_per_s.items():
        rows.append((f"electron rate: {src}", rate, "e-/s", "seed 001 Eq. 7"))
    rows += [
        ("exposure to full well", None if b.exposure_to_full_well_s is None else b.exposure_to_full_well_s * 1e3,
         "ms", "seed 001 Sec II"),
        ("signal", b.signal_e, "e-", ""),
    ]
    for term, value in b.noise_e.items():
        rows.append((f"noise: {term}", value, "e-", "seed 001 Sec II"))
    rows += [("SNR", b.snr, "", "seed 001 Sec II"), ("laser SNR", b.laser_snr, "", "laser e- / total noise")]
    for name, value, unit, src in rows:
        t.add_row(name, _fmt(value), unit, src)
    console.print(t)
