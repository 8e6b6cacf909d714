"""What :func:`qaccel.layout.layout_design` measured: :class:`LayoutResult`, the per-block table."""

from dataclasses import asdict, dataclass, field

from ..errors import UserError


@dataclass
class Seconds:
    place: float = 0.0
    route: float = 0.0
    magic: float = 0.0
    lvs: float = 0.0
    sta: float = 0.0
    gate_run: float = 0.0
    power: float = 0.0
    total: float = 0.0


@dataclass
class LayoutResult:
    """Everything :func:`layout_design` measured (areas µm², lengths µm, power mW)."""

    top: str
    outdir: str
    cells: int
    def_instances: int
    fill_cells: int
    die_um: tuple
    core_um: tuple
    die_area_um2: float
    core_area_um2: float
    cell_area_um2: float
    utilization: float
    wirelength_um: float
    wirelength_by_layer_um: dict
    vias: int
    density: float | None
    aspect_ratio: float
    drc: object
    lvs: object
    antenna: str
    pre_route_fmax_mhz: float | None
    post_route: object
    parasitics_pf: float
    gate_run: object = None
    power: list = field(default_factory=list)   # PowerFigures at the thesis clock and at Fmax
    blocks: dict = field(default_factory=dict)  # block -> row of the per-block table
    tools: dict = field(default_factory=dict)
    seconds: Seconds = field(default_factory=Seconds)
    files: dict = field(default_factory=dict)
    via_repairs: list = field(default_factory=list)   # qrouter's off-grid via opens repaired (.viarepair)

    def as_json(self):
        d = asdict(self)
        if d.get("gate_run"):
            d["gate_run"].pop("activity", None)
        return d


def core_box(components, macros):
    """The bounding box of the placed cells (fill included: the rows), µm."""
    xs = [(c.x, c.x + macros[c.macro][0]) for c in components]
    ys = [(c.y, c.y + macros[c.macro][1]) for c in components]
    return (min(a for a, _ in xs), min(a for a, _ in ys), max(b for _, b in xs), max(b for _, b in ys))


def block_table(d, instances, gate_pins, macros, lib_cells):
    """Per block: instances, cell area (Liberty), placed footprint (LEF), bounding box of its
    placed cells, routed length of the nets its cells drive, and its share of the whole."""
    drivers = {}
    for inst, pin, net, direction in gate_pins:
        if direction == "output":
            drivers[net] = instances[inst][2]
    wl = {}
    for w in d.wires:
        b = drivers.get(w.net, "(input ports)")
        wl[b] = wl.get(b, 0.0) + w.length
    total_wl = sum(wl.values()) or 1.0
    rows = {}
    for c in d.components:
        if c.name not in instances:
            continue
        b = instances[c.name][2]
        w, h = macros[c.macro]
        r = rows.setdefault(b, {"instances": 0, "cell_area_um2": 0.0, "placed_um2": 0.0, "box": [1e9, 1e9, -1e9, -1e9]})
        r["instances"] += 1
        r["cell_area_um2"] += lib_cells[c.macro].area if c.macro in lib_cells else 0.0
        r["placed_um2"] += w * h
        bx = r["box"]
        r["box"] = [min(bx[0], c.x), min(bx[1], c.y), max(bx[2], c.x + w), max(bx[3], c.y + h)]
    for b, r in rows.items():
        x1, y1, x2, y2 = r.pop("box")
        r["region_um2"] = round((x2 - x1) * (y2 - y1), 1)
        r["centre_um"] = (round((x1 + x2) / 2, 1), round((y1 + y2) / 2, 1))
        r["wire_um"] = round(wl.get(b, 0.0), 1)
        r["wire_share"] = round(wl.get(b, 0.0) / total_wl, 4)
        r["cell_area_um2"] = round(r["cell_area_um2"], 1)
        r["placed_um2"] = round(r["placed_um2"], 1)
    if "(input ports)" in wl:
        rows["(input ports)"] = {"instances": 0, "cell_area_um2": 0.0, "placed_um2": 0.0, "region_um2": 0.0,
                                 "centre_um": None, "wire_um": round(wl["(input ports)"], 1),
                                 "wire_share": round(wl["(input ports)"] / total_wl, 4)}
    return dict(sorted(rows.items(), key=lambda kv: -kv[1]["cell_area_um2"]))


class LayoutCheckFailed(UserError):
    """DRC errors or an LVS mismatch (exit status 1, after the reports are written)."""

    exit_status = 1


def layout_problems(res):
    """The DRC and LVS findings of a :class:`LayoutResult` as sentences (empty: clean)."""
    return ([f"DRC: {res.drc.errors} errors, first {res.drc.first}"] if res.drc.errors else []) + \
           ([f"LVS: {res.lvs.errors} errors, first {res.lvs.first}"] if res.lvs.errors else [])
