"""StartDraw against the contract's start_cell (docs/spec.md section 11.2), every size class."""

from amaranth.sim import Simulator
from hypothesis import given, settings, strategies as st

from gateware.blocks.start_draw import StartDraw
from qaccel.prng import start_cell


@settings(max_examples=10, deadline=None)
@given(rows=st.integers(1, 256), cols=st.integers(1, 256),
       draws=st.lists(st.integers(0, 2 ** 32 - 1), min_size=1, max_size=20))
def test_start_draw_names_the_contracts_cell(rows, cols, draws):
    dut = StartDraw(rows, cols)
    got = []

    async def bench(ctx):
        for r in draws + [0, 2 ** 32 - 1, 0xFFFF0000, 0x0000FFFF]:
            ctx.set(dut.r, r)
            got.append(((r), ctx.get(dut.a), ctx.get(dut.b)))

    sim = Simulator(dut)
    sim.add_testbench(bench)
    sim.run()
    for r, a, b in got:
        assert (a, b) == start_cell(r, rows, cols)
        assert a < rows and b < cols
