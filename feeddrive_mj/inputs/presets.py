"""The paper's scenarios as built-in presets (docs/conventions.md, "The paper's scenarios").

Each preset is a complete scenario file (TOML text), so that ``feeddrive presets --show NAME``
prints something a user can save, edit and run. Engine-neutral (standard library only).
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources

from feeddrive_mj.inputs import toml_text
from feeddrive_mj.inputs.scenario import ModalProvider, Scenario, ScenarioError, loads_scenario

#: The paper's machine, Section 3 (dimensionless set of eq 22: m = k2 = L = 1). Each value's
#: source is on its line.
PAPER_MACHINE_TOML = """\
[machine]            # the paper's dimensionless values (eq 22: m = k2 = L = 1)
m = 1.0              # hat m = m/m = 1 (eq 22)
M = 0.06             # not in the paper: uniform slab, M = 12 I_M / l^2 (docs/conventions.md)
L = 1.0              # hat L = L/L = 1 (eq 22)
a = 0.1              # hat a, Section 3
b = 0.1              # hat b, Section 3
c = 0.16             # hat c, Section 3
H = 0.01             # hat H, Section 3
H_P = 0.02           # hat H_P, Section 3
H_W = 0.016          # hat H_W, Section 3
I_B = 0.1            # hat I_B, Section 3
I_M = 0.0002         # hat I_M, Section 3
k1 = 5.0             # hat k1, Section 3
k2 = 1.0             # hat k2 = k2/k2 = 1 (eq 22; the printed "k2 = 5" is k3)
k3 = 5.0             # hat k3, Section 3 (printed as "k2 = 5")
c1 = 0.02            # hat zeta_1 = c1 / sqrt(k2 m), Section 3
c2 = 0.02            # hat zeta_2, Section 3
c3 = 0.02            # hat zeta_3, Section 3
mu = 0.1             # not in the paper: lubricated sliding guideway (docs/conventions.md)
g = 1e-6             # hat g = m g / (k2 L), Section 3
"""

_UNITS_TOML = """\
[units]              # the paper's dimensionless units (eq 22)
length = "L"
time = "sqrt(m/k2)"
force = "k2 L"
mass = "m"
"""


#: A high-speed feed axis in SI units (m, kg, s, N): a 200 kg table on preloaded ball guides
#: over a 1000 kg, 1.4 m bed. None of these numbers is from the paper; each line gives its
#: source or assumption, docs/scenario.md ("The SI machine") the reasoning.
SI_MACHINE_TOML = """\
[machine]            # a high-speed feed axis in SI (docs/scenario.md, "The SI machine")
m = 1000.0           # kg; assumed bed (steel weldment or casting, 1.4 m x 0.35 m section)
M = 200.0            # kg; assumed 150 kg table + 50 kg fixture and workpiece
L = 1.4              # m; assumed bed length: 0.9 m of travel for the 0.5 m table
a = 0.25             # m; P in the middle of a uniform table
b = 0.25             # m; l = a + b = 0.5 m, assumed table length
c = 0.3              # m; assumed cutting point 0.05 m right of the table's middle
H = 0.1              # m; P above the guideway line: 0.04 m carriage + half the 0.12 m table
H_P = 0.13           # m; nut 0.03 m below the guideway line (screw axis between the rails)
H_W = 0.15           # m; cutting point on a 0.09 m workpiece on the 0.12 m table
I_B = 175.0          # kg m^2; uniform block about its centroid: m (L^2 + 0.35^2) / 12
I_M = 4.4            # kg m^2; uniform slab about its centroid: M (l^2 + 0.12^2) / 12
k1 = 5.0e8           # N/m per interface: 2 size-35 carriages of ~0.5 kN/um, halved (assumed)
k2 = 1.0e8           # N/m per support: 2 levelling mounts of ~50 N/um (assumed)
k3 = 5.0e7           # N/m; horizontal anchorage, half of k2 (assumed)
c1 = 1.3e4           # N s/m; 3 % of critical for the table heave, 0.03 sqrt(2 k1 M) (assumed)
c2 = 2.2e4           # N s/m; 5 % of critical for the bed heave, 0.05 sqrt(2 k2 m) (assumed)
c3 = 2.2e4           # N s/m; 5 % of critical for the bed sway, 0.05 x 2 sqrt(k3 m) (assumed)
mu = 0.005           # rolling guides, of order 0.002 .. 0.005 (assumed)
g = 9.81             # m/s^2; standard gravity, 9.80665, to three figures
"""

_SI_UNITS_TOML = """\
[units]              # SI: `feeddrive modes` shows Hz and micrometres (docs/modes.md)
length = "m"
time = "s"
force = "N"
mass = "kg"
"""


@dataclass(frozen=True)
class Preset:
    """A built-in scenario and the paper figures it stands for.

    The paper's scenarios share the paper's machine, units and window rule (the defaults);
    another machine gives its own ``machine_toml`` and ``units_toml`` and ``paper=False``.
    """

    name: str
    figures: str
    description: str
    motion_toml: str
    t_end: float
    machine_toml: str = PAPER_MACHINE_TOML
    units_toml: str = _UNITS_TOML
    paper: bool = True
    cutting_comment: str = "Section 3: no cutting force"
    window_comment: str = "at least 40 time units after the stop (docs/conventions.md)"
    source: str = "Paper"
    #: The reference's tolerance, where the default is not enough (with its reason), or None.
    rtol: tuple[float, str] | None = None
    #: A ``[drive]`` table (docs/drive.md), or empty: the paper's ideal drive.
    drive_toml: str = ""

    def toml(self) -> str:
        """The preset as a scenario file."""
        return (
            f"# {self.description}\n# {self.source}: {self.figures}\n"
            f'name = "{self.name}"\n\n{self.machine_toml}\n[motion]\n{self.motion_toml}\n'
            f"[cutting]            # {self.cutting_comment}\nf_cx = 0.0\nf_cy = 0.0\n\n"
            f"[simulation]         # {self.window_comment}\n"
            f"t_end = {self.t_end!r}\n{self._rtol_line()}\n{self.units_toml}"
            + (f"\n{self.drive_toml}" if self.drive_toml else "")
        )

    def _rtol_line(self) -> str:
        if self.rtol is None:
            return ""
        value, reason = self.rtol
        return f"rtol = {value!r}          # {reason}\n"

    def scenario(self, modes: ModalProvider | None = None) -> Scenario:
        """The preset, parsed and validated (``modes``: the modal provider of a shaper given
        by ``mode = N``, :func:`~feeddrive_mj.inputs.scenario.scenario_from_dict`)."""
        return loads_scenario(
            self.toml(), name=self.name, source=f"preset {self.name}", modes=modes
        )


def _cyc(v_max: float, T: float) -> str:
    return (
        'profile = "cycloidal"  # eq 29\n'
        "s_start = 0.4        # table centred on the base (Section 3)\n"
        "s_end = 0.8          # right end of the table at the right end of the base\n"
        f"duration = {T!r}       # T; v_max = 2 (s_end - s_start) / T = {v_max:g}\n"
    )


PRESETS: dict[str, Preset] = {
    p.name: p
    for p in (
        Preset(
            "cycloidal-v0.01",
            "Section 3; Figs. 5-6 (cycloidal), 7-9 (v_max = 0.01), 10-14 (type 1, symmetric)",
            "Cycloidal program, v_max = 0.01, T = 80: the paper's baseline.",
            _cyc(0.01, 80.0),
            120.0,
        ),
        Preset(
            "constant-acceleration-v0.01",
            "Figs. 5-6 (constant acceleration)",
            "Constant acceleration to v_max = 0.01 at T/2, then constant deceleration to rest "
            "at T = 80.",
            'profile = "constant-acceleration"\ns_start = 0.4\ns_end = 0.8\n'
            "duration = 80.0       # same travel and time to v_max as the cycloid\n",
            120.0,
        ),
        Preset(
            "cycloidal-v0.02",
            "Figs. 7-9 (v_max = 0.02)",
            "Cycloidal program, v_max = 0.02 over the same travel: T = 40.",
            _cyc(0.02, 40.0),
            80.0,
        ),
        Preset(
            "cycloidal-v0.04",
            "Figs. 7-9 (v_max = 0.04; printed as 0.44)",
            "Cycloidal program, v_max = 0.04 over the same travel: T = 20.",
            _cyc(0.04, 20.0),
            60.0,
        ),
        Preset(
            "asymmetric-r0.25",
            "Figs. 10-14 (type 2: early peak)",
            "Asymmetric cycloidal, peak speed at r T = 0.25 T (high initial acceleration), T = 80.",
            'profile = "asymmetric-cycloidal"\ns_start = 0.4\ns_end = 0.8\nduration = 80.0\n'
            "peak_fraction = 0.25  # r: not in the paper (docs/conventions.md)\n",
            120.0,
        ),
        Preset(
            "asymmetric-r0.75",
            "Figs. 10-14 (type 3: late peak)",
            "Asymmetric cycloidal, peak speed at r T = 0.75 T (high deceleration at the end), "
            "T = 80.",
            'profile = "asymmetric-cycloidal"\ns_start = 0.4\ns_end = 0.8\nduration = 80.0\n'
            "peak_fraction = 0.75  # r: not in the paper (docs/conventions.md)\n",
            120.0,
        ),
        Preset(
            "si-high-speed-axis",
            "an SI machine, values assumed (docs/scenario.md)",
            "A high-speed feed axis in SI units: a cycloidal move of 0.5 m at up to 1 m/s "
            "(60 m/min) in 1 s.",
            'profile = "cycloidal"  # eq 29\n'
            "s_start = 0.2        # m\n"
            "s_end = 0.7          # m\n"
            "v_max = 1.0          # m/s (60 m/min): T = 2 (s_end - s_start) / v_max = 1 s\n",
            1.3,
            machine_toml=SI_MACHINE_TOML,
            units_toml=_SI_UNITS_TOML,
            paper=False,
            cutting_comment="no cutting force",
            window_comment="0.3 s after the stop: ten periods of the slowest mode",
            source="Beyond the paper",
            # N moves by 1.8e-5 of its static 1960 N here (stiff guideways): resolving its
            # motion to 1e-6 (docs/metrics.md) needs the reference's h1 to 2e-11 of its value;
            # the default 3e-13 leaves 2.4e-6 on N, 3e-14 leaves 3.2e-7 against MuJoCo
            rtol=(3e-14, "reference tolerance: N moves by 2e-5 of its value (docs/metrics.md)"),
        ),
    )
}

#: The paper's scenarios, in order (``feeddrive reproduce`` runs these).
PAPER_PRESETS: tuple[str, ...] = tuple(n for n, p in PRESETS.items() if p.paper)


#: The move files shipped with the package (package data ``feeddrive_mj/inputs/moves/``).
MOVES = resources.files("feeddrive_mj.inputs") / "moves"

_TRAVEL = "s_start = 0.4\ns_end = 0.8          # the paper's travel (Section 3)\n"
_BEYOND = "Beyond the paper"


def _beyond(name: str, figures: str, description: str, motion: str, t_end: float) -> Preset:
    return Preset(name, figures, description, motion, t_end, paper=False, source=_BEYOND)


#: Programs beyond the paper's, on the paper's machine and travel (docs/programs.md).
_PROGRAMS = (
    _beyond(
        "polynomial5-v0.01",
        "polynomial program, order 5 (docs/programs.md)",
        "Rest-to-rest polynomial of order 5, peak speed 0.01: T = 1.875 D / v_max = 75.",
        f'profile = "polynomial"\n{_TRAVEL}order = 5\nv_max = 0.01\n',
        120.0,
    ),
    _beyond(
        "polynomial7-v0.01",
        "polynomial program, order 7 (docs/programs.md)",
        "Rest-to-rest polynomial of order 7 (jerk zero at the ends), peak speed 0.01: "
        "T = 2.1875 D / v_max = 87.5.",
        f'profile = "polynomial"\n{_TRAVEL}order = 7\nv_max = 0.01\n',
        130.0,
    ),
    _beyond(
        "trapezoidal-v0.01",
        "trapezoidal program (docs/programs.md)",
        "Time-optimal under v_max = 0.01 and a_max = 5e-4: accelerate for 20, cruise "
        "for 20, decelerate for 20 (T = 60).",
        f'profile = "trapezoidal"\n{_TRAVEL}v_max = 0.01\na_max = 5e-4\n',
        100.0,
    ),
    _beyond(
        "s-curve-v0.01",
        "S-curve program (docs/programs.md)",
        "Time-optimal jerk-limited move under v_max = 0.01, a_max = 5e-4, "
        "j_max = 1e-4: seven segments, T = 65.",
        f'profile = "s-curve"\n{_TRAVEL}v_max = 0.01\na_max = 5e-4\nj_max = 1e-4\n',
        110.0,
    ),
    _beyond(
        "tabulated-reversal",
        "tabulated program (docs/programs.md)",
        "A move given as 41 samples (t, s) every 2 time units, from 0.4 to 0.8 in T = 80 "
        "with two reversals (a back-off in the middle), quintic spline.",
        'profile = "tabulated"  # s_start = 0.4 and s_end = 0.8 come from the file\n'
        f"file = {toml_text.value(str(MOVES / 'reversal.csv'))}\n",
        120.0,
    ),
    _beyond(
        "constant-acceleration-v0.01-zv",
        "input shaper on the paper's program (docs/programs.md)",
        "The constant-acceleration program of Figs. 5-6 with a ZV shaper on the table's "
        "pitch mode (mode 5 at s_end, 21.7 rad/time).",
        'profile = "constant-acceleration"\ns_start = 0.4\ns_end = 0.8\n'
        "duration = 80.0\n\n[motion.shaper]\n"
        'type = "ZV"\nmode = 5             # table pitch: frequency and damping ratio\n',
        130.0,
    ),
    _beyond(
        "cycloidal-v0.04-zvd-ei",
        "two input shapers (docs/programs.md)",
        "The cycloid of Figs. 7-9 at v_max = 0.04 with a ZVD shaper on the base's pitch "
        "(mode 2) and an EI shaper on the table's pitch (mode 5), in turn.",
        f"{_cyc(0.04, 20.0)}\n[[motion.shaper]]\n"
        'type = "ZVD"\nmode = 2             # base pitch and heave, 2.14 rad/time\n\n'
        '[[motion.shaper]]\ntype = "EI"\nmode = 5             # table pitch\n'
        "tolerance = 0.05\n",
        70.0,
    ),
)
PRESETS.update({p.name: p for p in _PROGRAMS})
#: The presets of the programs beyond the paper (tests/test_program_agreement.py runs them).
PROGRAM_PRESETS: tuple[str, ...] = tuple(p.name for p in _PROGRAMS)


#: The paper's machine with a servo drive whose axial mode (38 rad/time on the loop) lies above
#: the table's pitch (21.7): docs/drive.md, "The preset servo-v0.01", gives each value's reason.
SERVO_V001_DRIVE_TOML = """\
[drive]              # a servo drive on the paper's machine (docs/drive.md, "servo-v0.01")
type = "servo"
k_a = 50.0           # axial stiffness: sqrt(k_a (1/m_d + 1/M)) = 36.5 > 21.7 (table pitch)
c_a = 0.05           # 2.6 % of critical for that mode, 0.05 / (2 sqrt(k_a m_d M / (m_d + M)))
m_d = 0.1            # drive inertia at the nut, 1.7 M (a screw of short lead on a large motor)
c_d = 0.0            # no viscous drag in the drive
feedback = "motor"   # rotary encoder, y = u (semi-closed loop, the common case)
K_p = 1.0            # position gain: 1/K_p = 1, a fiftieth of the move time T = 80
K_v = 1.0            # velocity gain: velocity bandwidth K_v / (M + m_d) = 6.25 > 6 K_p
T_i = 3.0            # integral time: corner 1/T_i = 0.33, well below the velocity bandwidth
tau_c = 0.0          # ideal force loop
k_vff = 1.0          # full velocity feedforward
k_aff = 0.0          # no acceleration feedforward
friction_velocity = 1e-4  # v_s: 1 % of v_max = 0.01
"""

#: A real-size ball-screw axis in SI on the SI machine: docs/drive.md, "The preset
#: si-servo-axis", gives the sources and the arithmetic of each value.
SI_SERVO_DRIVE_TOML = """\
[drive]              # a ball-screw axis in SI (docs/drive.md, "si-servo-axis")
type = "servo"
k_a = 1.8e8          # N/m; screw 2.9e8 (root 35 mm, 0.7 m) in series with nut and bearing 1e9 each
c_a = 6600.0         # N s/m; 2 % of critical for the axial mode (173 Hz)
m_d = 622.0          # kg; J (2 pi / lead)^2: J = 6.3e-3 kg m^2 (motor, coupling, screw), lead 20 mm
c_d = 490.0          # N s/m; B (2 pi / lead)^2, B = 5e-3 N m s/rad
feedback = "motor"   # rotary encoder (semi-closed loop)
K_p = 30.0           # 1/s; position gain ("Kv factor" 1.8 m/min per mm)
K_v = 2.07e5         # N s/m; velocity bandwidth 40 Hz: 2 pi 40 (M + m_d)
T_i = 0.01           # s; integral corner 100 rad/s (16 Hz)
tau_c = 1.6e-4       # s; current loop of 1 kHz bandwidth
k_vff = 1.0          # full velocity feedforward
k_aff = 1.0          # full acceleration feedforward, mass M + m_d
friction_velocity = 1e-3  # m/s; v_s: 0.1 % of the peak speed 1 m/s
"""

#: The servo drive's presets (docs/drive.md): the paper's program and the SI axis, driven.
_SERVO = (
    Preset(
        "servo-v0.01",
        "servo drive on the paper's machine and program (docs/drive.md)",
        "The paper's baseline (cycloidal, v_max = 0.01, T = 80) driven by a servo drive: "
        "screw-nut spring, drive inertia, P position and PI velocity loops.",
        _cyc(0.01, 80.0),
        120.0,
        paper=False,
        source=_BEYOND,
        drive_toml=SERVO_V001_DRIVE_TOML,
    ),
    Preset(
        "si-servo-axis",
        "an SI ball-screw axis, values from published orders of magnitude (docs/drive.md)",
        "The SI high-speed axis (0.5 m at up to 1 m/s in 1 s) driven by a real-size servo "
        "drive: 20 mm lead screw, 173 Hz axial mode, 40 Hz velocity loop.",
        'profile = "cycloidal"  # eq 29\n'
        "s_start = 0.2        # m\n"
        "s_end = 0.7          # m\n"
        "v_max = 1.0          # m/s (60 m/min): T = 1 s\n",
        1.3,
        machine_toml=SI_MACHINE_TOML,
        units_toml=_SI_UNITS_TOML,
        paper=False,
        cutting_comment="no cutting force",
        window_comment="0.3 s after the stop",
        source=_BEYOND,
        drive_toml=SI_SERVO_DRIVE_TOML,
    ),
)
PRESETS.update({p.name: p for p in _SERVO})
#: The presets with a servo drive.
SERVO_PRESETS: tuple[str, ...] = tuple(p.name for p in _SERVO)


def preset(name: str, modes: ModalProvider | None = None) -> Scenario:
    """The built-in scenario ``name`` (see :data:`PRESETS`; ``modes``: the modal provider a
    preset shaped by ``mode = N`` needs, ``feeddrive_mj.preset`` passes the reference's)."""
    try:
        spec = PRESETS[name]
    except KeyError:
        raise ScenarioError(
            f"preset: unknown name {name!r}; choose one of {', '.join(PRESETS)}"
        ) from None
    return spec.scenario(modes)


def paper_machine():
    """The paper's machine (Section 3 with the assumptions of docs/conventions.md)."""
    return preset("cycloidal-v0.01").machine
