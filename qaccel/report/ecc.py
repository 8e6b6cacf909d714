"""What a memory code costs and buys (docs/spec.md section 10), as report lines and metrics: the area and
Fmax of each code next to no code (``qaccel synth --ecc``, ``qaccel flow --ecc``, the sweep) and the
counts of fault campaigns. :mod:`qaccel.flow.ecc` produces the figures."""

from dataclasses import dataclass

from qaccel import ecc as code
from qaccel.ecc import OUTCOMES


@dataclass
class EccCost:
    """One code's synthesis figures: ``stored_bits`` per word of each memory (``{"env": 6, "policy": 22}``)."""

    mode: str
    stored_bits: dict
    area_um2: float
    cells: int
    flip_flops: int
    fmax_mhz: float | None
    critical_path: str

    @classmethod
    def of(cls, mode, report, word_bits):
        """The figures of ``report`` (a SynthReport with its ASIC part) for code ``mode``; ``word_bits``:
        ``{memory: data bits}``."""
        a, t = report.asic, report.timing
        return cls(mode, {k: code.stored_bits(mode, w) for k, w in word_bits.items()}, a.total_um2,
                   a.total_cells, a.total_flip_flops, t.fmax_mhz, t.critical_path)


@dataclass
class EccCosts:
    """The flow's memory-protection section (``report.json`` ``ecc_costs``, ``qaccel flow --ecc``): the
    :class:`EccCost` row of the inference top under each code, the first ``none``."""

    costs: list  # of EccCost

    def lines(self):
        """Its markdown lines (:func:`cost_lines`)."""
        return cost_lines(self.costs)

    def metrics(self):
        """Its metrics (:func:`cost_metrics`, ``qaccel__ecc__MODE__*``)."""
        return cost_metrics(self.costs)


def inference_words(image):
    """The data bits of a word of each inference memory."""
    return {"env": 2, "policy": image.word_bits}


def learner_words(cfg):
    """The data bits of a word of each learner memory (a Q entry, a policy word of A + W bits)."""
    return {"env": 2, "q entry": cfg.q_bits, "policy": (cfg.n_actions - 1).bit_length() + cfg.q_bits}


def _delta(x, base, unit, digits=0):
    if x is None or base is None:
        return "-"
    return f"{x - base:+,.{digits}f} {unit} ({100 * (x - base) / base:+.0f} %)"


def cost_lines(costs, what="accelerator"):
    """Markdown lines: the table of :class:`EccCost` rows, the first one the baseline (no code)."""
    base = next((c for c in costs if c.mode == "none"), costs[0])
    out = ["## Memory protection: what each code costs", "",
           f"The same {what} with each memory code (docs/spec.md section 10.1), OSU018 cells and OpenSTA as above. "
           "Without a code, synthesis removes what the datapath never reads (the value field of a policy "
           "word); with one, the decoder reads every stored bit, so the whole word and its check bits are "
           "kept: much of the area is that storage.", "",
           "| code | stored bits per word | area µm² | vs none | flip-flops | Fmax MHz | vs none | critical path |",
           "|---|---|---|---|---|---|---|---|"]
    for c in costs:
        bits = ", ".join(f"{k} {v}" for k, v in c.stored_bits.items())
        fmax = "n/a" if c.fmax_mhz is None else f"{c.fmax_mhz:.1f}"
        d_area, d_fmax = (("baseline", "baseline") if c is base else
                          (_delta(c.area_um2, base.area_um2, "µm²"), _delta(c.fmax_mhz, base.fmax_mhz, "MHz", 1)))
        out.append(f"| {c.mode} | {bits} | {c.area_um2:,.0f} | {d_area} | {c.flip_flops} | {fmax} | {d_fmax} | "
                   f"`{c.critical_path}` |")
    return out + [""]


def cost_metrics(costs, prefix="qaccel__ecc"):
    """``{prefix}__MODE__instance__area``, ``__flip_flop__count``, ``__fmax__mhz`` of each cost row."""
    m = {}
    for c in costs:
        m[f"{prefix}__{c.mode}__instance__area"] = c.area_um2
        m[f"{prefix}__{c.mode}__flip_flop__count"] = c.flip_flops
        m[f"{prefix}__{c.mode}__fmax__mhz"] = c.fmax_mhz
    return m


def campaign_lines(campaigns):
    """Markdown lines: one row per campaign (code, flipped bits), the counts and rates."""
    out = ["## Fault injection", "",
           "Each run gets one upset: 1 or 2 bits of a stored word flipped from the simulator at a random cycle, "
           "every stored bit (data and check) equally likely; the run is compared with the model's fault-free "
           "records (docs/spec.md section 10.4).", "",
           "| code | bits | runs | masked | corrected | detected | silent | unexpected | seconds |",
           "|---|---|---|---|---|---|---|---|---|"]
    for c in campaigns:
        cells = " | ".join(f"{getattr(c, k):,} ({100 * c.rates.get(k, 0):.2f} %)" for k in OUTCOMES)
        out.append(f"| {c.ecc} | {c.bits} | {c.injected:,} | {cells} | {c.unexpected} | {c.seconds:.1f} |")
    return out + [""]


def campaign_metrics(campaigns):
    """``qaccel__faults__MODE__BITSbit__RATE`` for each outcome, and the unexpected count."""
    m = {}
    for c in campaigns:
        for k in OUTCOMES:
            m[f"qaccel__faults__{c.ecc}__{c.bits}bit__{k}__rate"] = c.rates.get(k, 0.0)
        m[f"qaccel__faults__{c.ecc}__{c.bits}bit__unexpected__count"] = c.unexpected
    return m


def sweep_lines(rows):
    """Markdown lines of the sweep's memory-protection table: per configuration (``rows``: the sweep's
    rows, each with ``ecc`` a pair of :class:`EccCost`, none and the code) the area and Fmax of both."""
    rows = [r for r in rows if getattr(r, "ecc", None)]
    if not rows:
        return []
    mode = rows[0].ecc[1].mode
    out = [f"## Memory protection: {mode} next to no code", "",
           f"Every one-agent configuration synthesised again with `--ecc {mode}` (docs/spec.md section 10.1; "
           "ASIC only; the two-agent top has no code).", "",
           f"| states | grid | actions | top | area mm² none | area mm² {mode} | vs none | Fmax MHz none "
           f"| Fmax MHz {mode} | vs none | flip-flops none / {mode} |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        base, c = r.ecc
        fb = "n/a" if base.fmax_mhz is None else f"{base.fmax_mhz:.1f}"
        fc = "n/a" if c.fmax_mhz is None else f"{c.fmax_mhz:.1f}"
        out.append(f"| {r.states} | {r.rows}x{r.cols} | {r.actions} | {getattr(r, 'arch', 'thesis')} | "
                   f"{base.area_um2 / 1e6:.4f} | "
                   f"{c.area_um2 / 1e6:.4f} | {_delta(c.area_um2, base.area_um2, 'µm²')} | {fb} | {fc} | "
                   f"{_delta(c.fmax_mhz, base.fmax_mhz, 'MHz', 1)} | {base.flip_flops} / {c.flip_flops} |")
    return out + [""]
