"""Engine data: load, validate and convert an engine description (TOML) to SI.

An engine file (``data/engines/*.toml``) has one table per subsystem. A value is
either a plain number or an inline table ``{ value = ..., note = "...", source = "..." }``
so that every estimated value carries its reason and source next to it. The unit is
the key's suffix (``bore_mm``, ``spring_load_N``, ``oil_temperature_C``...). On load
every key is checked against :data:`SCHEMA` (presence, type, physical range) and a
problem raises :class:`~enginelab.errors.EngineDataError` naming the file and key.

Inside the package the values are SI with the suffix stripped: ``eng.geometry.bore``
is in metres. Keys ending in ``_rpm`` and ``_deg`` keep their name and unit (speed
and crank angle are parameters that users think of in those units).
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

from ._paths import ENGINES_DIR
from ._toml import check_keys, nearest, read_toml
from .errors import EngineDataError, InputError
from .units import KW, MM, key_to_si


@dataclass(frozen=True)
class Field:
    """Schema entry: kind ('float', 'int', 'str', 'list_int', 'list_float'), open/closed range."""

    kind: str = "float"
    lo: float | None = None  # value must be > lo (or >= lo when lo_incl)
    hi: float | None = None  # value must be <= hi
    required: bool = True
    lo_incl: bool = False
    doc: str = ""


F = Field
# One table per section. Thermodynamic sections are added by their modules' owners:
# keep each section's dict self-contained.
SCHEMA: dict[str, dict[str, Field]] = {
    "engine": {
        "name": F("str"),
        "cylinders": F("int", 0, 24),
        "firing_order": F("list_int"),
        "rated_speed_rpm": F("float", 0, 20000),
        "rated_power_kW": F("float", 0, 1e6),
        "max_firing_pressure_bar": F("float", 1, 500, required=False),
        "bmep_bar": F("float", 0, 60, required=False),
        "bsfc_g_kWh": F("float", 100, 400, required=False),
    },
    "geometry": {
        "bore_mm": F("float", 0, 2000),
        "stroke_mm": F("float", 0, 4000),
        "conrod_length_mm": F("float", 0, 10000),
        "compression_ratio": F("float", 1, 40),
    },
    "rings": {
        "n_compression": F("int", 0, 10, lo_incl=True),
        "n_oil": F("int", 0, 10, lo_incl=True),
        "compression_ring_width_mm": F("float", 0, 50),
        "oil_ring_width_mm": F("float", 0, 50),
        "ring_height_mm": F("float", 0, 50),
        "radial_thickness_mm": F("float", 0, 100),
        "fitting_factor": F("float", 0, 1),
        "youngs_modulus_MPa": F("float", 0, 1e6),
    },
    "skirt": {
        "length_mm": F("float", 0, 2000),
        "film_thickness_um": F("float", 0, 1000),
    },
    "valve_train": {
        "valves_per_cylinder": F("int", 0, 8),
        "spring_load_N": F("float", 0, 1e5, lo_incl=True),
    },
    "bearings": {
        "journal_radius_mm": F("float", 0, 1000),
        # inertia option and first-principles cross-checks (enginelab.friction, friction_checks)
        "reciprocating_mass_kg": F("float", 0, 1e5, required=False, lo_incl=True),
        "rotating_mass_kg": F("float", 0, 1e5, required=False, lo_incl=True),
        "width_mm": F("float", 0, 1000, required=False),
        "radial_clearance_mm": F("float", 0, 10, required=False),
        "n_main": F("int", 0, 30, required=False),
    },
    "friction": {
        "n_ref_rpm": F("float", 0, 20000),
        # reading choices of the thesis' equations (enginelab.friction.READINGS, docs/friction.md)
        "pressure_reading": F("str", required=False),
        "ring_radius_reading": F("str", required=False),
        "bearing_loads": F("str", required=False),
        "ring_temperature_reading": F("str", required=False),
        "scale": F("float", 0, 100, required=False),
    },
    "oil": {
        "grade": F("str"),
        "ring_temperature_C": F("float", -50, 300, required=False),
        "ring_temperature_rise_K": F("float", -50, 100, required=False, lo_incl=True),
        "skirt_temperature_C": F("float", -50, 300),
        "bearing_temperature_C": F("float", -50, 300),
        "auxiliaries_temperature_C": F("float", -50, 300),
    },
    # ---- thermodynamic sections (optional in a friction-only engine file) ----
    # owned by: cylinder (valves, heat transfer, combustion)
    "timing": {
        "ivo_deg": F("float", -720, 720, lo_incl=True),
        "ivc_deg": F("float", -720, 720, lo_incl=True),
        "evo_deg": F("float", -720, 720, lo_incl=True),
        "evc_deg": F("float", -720, 720, lo_incl=True),
        "injection_start_deg": F("float", -90, 60, lo_incl=True),
    },
    "valves": {
        "n_inlet": F("int", 0, 8),
        "n_exhaust": F("int", 0, 8),
        "inlet_diameter_mm": F("float", 0, 1000),
        "exhaust_diameter_mm": F("float", 0, 1000),
        "stem_diameter_mm": F("float", 0, 200, lo_incl=True),
        "inlet_max_lift_mm": F("float", 0, 500),
        "exhaust_max_lift_mm": F("float", 0, 500),
        "ramp_lift_mm": F("float", 0, 50, lo_incl=True, doc="lift at the end of each cam ramp"),
        "ramp_deg": F("float", 0, 90, lo_incl=True, doc="crank angle of each cam ramp"),
        "cd_lift_over_d": F("list_float"),
        "cd_inlet": F("list_float"),
        "cd_exhaust": F("list_float"),
    },
    "combustion": {
        "fuel": F("str"),
        "duration_deg": F("float", 0, 360),
        "delay_A": F("float", 0, 1e3),
        "delay_exponent": F("float", 0, 5),
        "delay_activation_temperature_K": F("float", 0, 1e5),
        "beta_a": F("float", 0, 10, lo_incl=True),
        "beta_b": F("float", 0, 5, lo_incl=True),
        "beta_c": F("float", 0, 5, lo_incl=True),
        "premixed_K2": F("float", 0, 1e5),
        "diffusion_K3_a": F("float", 0, 1e3),
        "diffusion_K3_b": F("float", -5, 5),
        "diffusion_K4_a": F("float", 0, 10),
        "duration_reference_phi": F("float", 0, 2),
        "duration_reference_speed_rpm": F("float", 0, 20000),
        "duration_phi_exponent": F("float", -5, 5),
        "duration_speed_exponent": F("float", -5, 5),
    },
    "heat_transfer": {
        "multiplier": F("float", 0, 10, lo_incl=True),
        "piston_temperature_C": F("float", 0, 1000),
        "head_temperature_C": F("float", 0, 1000),
        "liner_temperature_C": F("float", 0, 1000),
        "motored_polytropic_exponent": F("float", 1, 2),
        # wall-to-coolant resistance model (enginelab.heat_transfer, wall_temperature_kernel)
        **{
            f"{w}_{k}": f
            for w in ("head", "piston", "liner")
            for k, f in (
                ("wall_thickness_mm", F("float", 0, 200)),
                ("wall_conductivity", F("float", 0, 500, doc="[W/(m K)]")),
                ("coolant_htc", F("float", 0, 1e6, doc="coolant-side coefficient [W/(m^2 K)]")),
                ("coolant_temperature_C", F("float", -50, 300)),
            )
        },
    },
    # owned by: turbo (compressor, turbine, charge-air cooler, receivers, ambient)
    "turbocharger": {
        "compressor_map": F("str"),
        "compressor_surge_line": F("str"),
        "turbine_map": F("str"),
        "reference_temperature_K": F("float", 0, 1000),
        "reference_pressure_bar": F("float", 0, 10),
        "rated_speed_rpm": F("float", 0, 1e6),
        "inertia_kg_m2": F("float", 0, 10),
        "mechanical_efficiency": F("float", 0, 1),
        "compressor_speed_factor_rpm": F("float", 0, 1e6),
        "compressor_flow_factor_kg_s": F("float", 0, 1e3),
        "compressor_pr_factor": F("float", 0, 10),
        "compressor_eta_factor": F("float", 0, 2),
        "turbine_speed_factor": F("float", 0, 1e6, doc="N/sqrt(T3) of speed_norm = 1 [rpm K^-0.5]"),
        "turbine_flow_factor": F(
            "float", 0, 1, doc="mdot sqrt(T3)/p3 of flow_param_norm = 1 [kg s^-1 K^0.5 Pa^-1]"
        ),
        "turbine_pr_factor": F("float", 0, 10),
        "turbine_eta_factor": F("float", 0, 2),
        "match_air_flow_kg_s": F("float", 0, 1e3),
        "match_exhaust_flow_kg_s": F("float", 0, 1e3),
        "match_compressor_pressure_ratio": F("float", 1, 20),
        "match_compressor_efficiency": F("float", 0, 1),
        "match_turbine_pressure_ratio": F("float", 1, 20),
        "match_turbine_efficiency": F("float", 0, 1),
        "match_turbine_inlet_temperature_K": F("float", 200, 2000),
        "match_charge_air_pressure_bar": F("float", 0, 20),
    },
    "cooler": {
        "coolant_temperature_C": F("float", -50, 200),
        "effectiveness_rated": F("float", 0, 0.9999),
        "rated_mass_flow_kg_s": F("float", 0, 1e3),
        "ntu_flow_exponent": F("float", 0, 1, lo_incl=True),
        "pressure_drop_rated_bar": F("float", 0, 5, lo_incl=True),
        "rated_inlet_pressure_bar": F("float", 0, 20),
        "rated_inlet_temperature_C": F("float", -50, 1000),
    },
    "receivers": {
        "inlet_volume_dm3": F("float", 0, 1e5),
        "exhaust_volume_dm3": F("float", 0, 1e5),
    },
    "ambient": {
        "pressure_bar": F("float", 0, 10),
        "temperature_C": F("float", -100, 100),
    },
    # owned by: engine model (crankshaft, load, governor)
    "crankshaft": {
        "inertia_kg_m2": F("float", 0, 1e6),
        "crankcase_pressure_bar": F("float", 0, 10),
    },
    "operating_line": {
        "load_fraction": F(
            "list_float", doc="loads of the line's points, fraction of the rating [-]"
        ),
        "speed_rpm": F("list_float", doc="engine speed at each load [rpm]"),
    },
    "governor": {
        "kp": F("float", 0, 1000, lo_incl=True),
        "ki": F("float", 0, 1000, lo_incl=True),
        "fuel_limit_factor": F("float", 0, 10),
        "limiter_min_air_fuel_equivalence": F("float", 0, 10),
        "idle_fuel_fraction": F("float", 0, 1, lo_incl=True),
        "speed_filter_time_constant_s": F("float", 0, 10),
    },
}
del F

#: The sections the engine model needs (it checks for them with :meth:`Engine.require`).
ENGINE_MODEL_SECTIONS = (
    "timing",
    "valves",
    "combustion",
    "heat_transfer",
    "turbocharger",
    "cooler",
    "receivers",
    "ambient",
    "crankshaft",
    "governor",
)
# Sections that a friction-only engine file (post-processing a measured trace) may leave out;
# the engine model checks for them itself and says which one is missing.
_OPTIONAL_SECTIONS: set[str] = {"operating_line", *ENGINE_MODEL_SECTIONS}


class Section(SimpleNamespace):
    """SI values of one engine-file table, as attributes (``eng.geometry.bore`` [m])."""

    def as_dict(self):
        return dict(vars(self))


class Engine:
    """An engine description, validated and in SI.

    Use :meth:`Engine.load` with a bundled name (``"man-5l16-24"``) or a TOML path.
    ``eng.raw`` keeps the file's values in file units, ``eng.notes`` the note/source
    of every estimated value. :meth:`replace` returns a validated modified copy.
    """

    def __init__(self, raw: dict, source: str = "<dict>"):
        self.source = str(source)
        self.raw = copy.deepcopy(raw)
        self.notes: dict[str, dict[str, str]] = {}
        values = self._validate(self.raw)
        for sec, kv in values.items():
            setattr(self, sec, Section(**kv))
        self._derive()

    # ------------------------------------------------------------------ loading
    @classmethod
    def load(cls, name_or_path) -> Engine:
        """Load a bundled engine by name (see :func:`available`) or a TOML file by path."""
        if isinstance(name_or_path, Engine):
            return name_or_path
        if not isinstance(name_or_path, (str, os.PathLike)):
            raise InputError(
                f"engine must be an Engine, a bundled engine's name ({', '.join(cls.available())}) "
                f"or a path to a .toml file, got {type(name_or_path).__name__}"
            )
        path = _resolve(name_or_path)
        return cls(read_toml(path), source=path)

    @staticmethod
    def available() -> list[str]:
        """Names of the bundled engines (``data/engines/*.toml``)."""
        return sorted(p.stem.replace("_", "-") for p in ENGINES_DIR.glob("*.toml"))

    def replace(self, changes: dict | None = None, **kw) -> Engine:
        """A validated copy with some file-unit values changed.

        Keys are ``"section.key"`` as in the file, e.g.
        ``eng.replace({"skirt.film_thickness_um": 15})``; keyword form uses a double
        underscore: ``eng.replace(skirt__film_thickness_um=15)``.
        """
        raw = copy.deepcopy(self.raw)
        items = dict(changes or {})
        items.update({k.replace("__", ".", 1): v for k, v in kw.items()})
        for dotted, val in items.items():
            parts = dotted.split(".")
            node = raw
            for p in parts[:-1]:
                node = node.setdefault(p, {})
            old = node.get(parts[-1])
            if isinstance(old, dict) and "value" in old:
                old = dict(old)
                old["value"] = val
                node[parts[-1]] = old
            else:
                node[parts[-1]] = val
        return Engine(raw, source=f"{self.source} (modified)")

    # --------------------------------------------------------------- validation
    def _validate(self, raw: dict) -> dict[str, dict]:
        src = self.source
        out: dict[str, dict] = {}
        for sec in raw:
            if sec not in SCHEMA:
                near = nearest(sec, SCHEMA)
                hint = f"did you mean [{near}]?" if near else f"known tables: {', '.join(SCHEMA)}"
                raise EngineDataError(f"{src}: unknown table [{sec}]; {hint}")
        for sec, fields in SCHEMA.items():
            table = raw.get(sec)
            if table is None:
                if sec in _OPTIONAL_SECTIONS or not any(f.required for f in fields.values()):
                    continue
                raise EngineDataError(
                    f"{src}: missing table [{sec}]; add it (see data/engines/man_5l16_24.toml)"
                )
            if not isinstance(table, dict):
                raise EngineDataError(f"{src}: [{sec}] must be a table")
            # unknown keys first: a typo (bore_mn) is named as such, not as "bore_mm is missing";
            # a sub-table without 'value' (friction.coefficients) is kept as it is
            check_keys(
                {k: v for k, v in table.items() if not (isinstance(v, dict) and "value" not in v)},
                fields,
                src,
                sec,
            )
            sec_out = {}
            for key, field in fields.items():
                where = f"{src}: {sec}.{key}"
                if key not in table:
                    if field.required:
                        raise EngineDataError(f"{where} is missing; add it to [{sec}]")
                    continue
                entry = table[key]
                if isinstance(entry, dict):
                    if "value" not in entry:
                        raise EngineDataError(
                            f"{where} is a table without 'value'; write {{ value = ..., note = ... }}"
                        )
                    self.notes[f"{sec}.{key}"] = {
                        k: str(v) for k, v in entry.items() if k != "value"
                    }
                    entry = entry["value"]
                value = _check_value(where, field, entry)
                name, fac, off = key_to_si(key)
                if field.kind == "float":
                    value = value * fac + off
                elif field.kind == "list_float":
                    value = [v * fac + off for v in value]
                sec_out[name] = value
            for key, val in table.items():
                if key not in fields:
                    sec_out[key] = copy.deepcopy(val)  # sub-table, e.g. friction.coefficients
            out[sec] = sec_out
        return out

    def _derive(self):
        g = self.geometry
        e = self.engine
        src = self.source
        if g.conrod_length <= g.stroke / 2:
            raise EngineDataError(
                f"{src}: geometry.conrod_length_mm ({g.conrod_length / MM:g}) must be longer than the crank radius "
                f"({g.stroke / 2 / MM:g} mm = stroke/2)"
            )
        fo = e.firing_order
        if sorted(fo) != list(range(1, e.cylinders + 1)):
            raise EngineDataError(
                f"{src}: engine.firing_order {fo} must list each cylinder 1..{e.cylinders} exactly once"
            )
        ol = getattr(self, "operating_line", None)
        if ol is not None:
            x, n = ol.load_fraction, ol.speed_rpm
            if len(x) != len(n) or len(x) < 2:
                raise EngineDataError(
                    f"{src}: operating_line.load_fraction and speed_rpm need the same number (>= 2) "
                    f"of points, got {len(x)} and {len(n)}"
                )
            if any(b <= a for a, b in zip(x, x[1:])) or any(v <= 0 for v in n):
                raise EngineDataError(
                    f"{src}: operating_line.load_fraction must increase and speed_rpm be > 0 rpm"
                )
        g.crank_radius = g.stroke / 2.0
        g.piston_area = math.pi * g.bore**2 / 4.0
        g.swept_volume = g.piston_area * g.stroke
        g.clearance_volume = g.swept_volume / (g.compression_ratio - 1.0)
        g.total_swept_volume = g.swept_volume * e.cylinders

    # ------------------------------------------------------------------ helpers
    def require(self, *sections: str) -> None:
        """Raise EngineDataError unless the file has every named table (e.g. for the engine model)."""
        missing = [s for s in sections if not hasattr(self, s)]
        if missing:
            raise EngineDataError(
                f"{self.source}: missing table(s) {', '.join('[' + m + ']' for m in missing)} needed for this "
                f"calculation; see data/engines/man_5l16_24.toml for their keys"
            )

    def require_model(self) -> None:
        """Raise EngineDataError unless the file has every table the engine model needs
        (:data:`ENGINE_MODEL_SECTIONS`): a friction-only file is told so before any run."""
        self.require(*ENGINE_MODEL_SECTIONS)

    @property
    def name(self) -> str:
        return self.engine.name

    def firing_offsets_deg(self):
        """Crank angle [deg] by which each cylinder (1..z, in cylinder order) lags cylinder 1.

        With firing order 1-3-5-4-2 and 720/z degrees between firings, cylinder 3
        fires 144 deg after cylinder 1, cylinder 5 at 288 deg, and so on. Cylinder k's
        own crank angle is theta_k = theta_1 - offset_k.
        """
        z = self.engine.cylinders
        step = 720.0 / z
        offsets = [0.0] * z
        for rank, cyl in enumerate(self.engine.firing_order):
            offsets[cyl - 1] = rank * step
        return offsets

    def __repr__(self):
        g = self.geometry
        return (
            f"<Engine {self.name!r}: {self.engine.cylinders} cyl, bore {g.bore / MM:g} mm, stroke {g.stroke / MM:g} mm, "
            f"eps {g.compression_ratio:g}, {self.engine.rated_power / KW:g} kW at {self.engine.rated_speed_rpm:g} rpm>"
        )


def _check_value(where, field: Field, v):
    kind = field.kind
    if kind == "str":
        if not isinstance(v, str):
            raise EngineDataError(f"{where} must be text, got {v!r}")
        return v
    if kind in ("list_int", "list_float"):
        if not isinstance(v, list) or not all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in v
        ):
            raise EngineDataError(f"{where} must be a list of numbers, got {v!r}")
        return [int(x) for x in v] if kind == "list_int" else [float(x) for x in v]
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise EngineDataError(f"{where} must be a number, got {v!r}")
    if kind == "int":
        if int(v) != v:
            raise EngineDataError(f"{where} must be a whole number, got {v!r}")
        v = int(v)
    else:
        v = float(v)
        if not math.isfinite(v):
            raise EngineDataError(f"{where} must be finite, got {v!r}")
    if field.lo is not None and (v < field.lo if field.lo_incl else v <= field.lo):
        op = ">=" if field.lo_incl else ">"
        raise EngineDataError(f"{where} = {v!r} is not physical: it must be {op} {field.lo:g}")
    if field.hi is not None and v > field.hi:
        raise EngineDataError(f"{where} = {v!r} is not physical: it must be <= {field.hi:g}")
    return v


def _resolve(name_or_path) -> Path:
    p = Path(name_or_path)
    if p.suffix.lower() == ".toml" or p.exists() or "/" in str(name_or_path):
        if not p.exists():
            raise EngineDataError(
                f"{p}: no such engine file; give a path to a TOML file or one of {Engine.available()}"
            )
        return p
    cand = ENGINES_DIR / (str(name_or_path).replace("-", "_").lower() + ".toml")
    if not cand.exists():
        raise EngineDataError(
            f"unknown engine {name_or_path!r}; bundled engines are {Engine.available()} (or give a path to a .toml file)"
        )
    return cand
