"""The iverilog and gate backends: generated Verilog, or the OSU018 netlist with its cell models, under Icarus Verilog."""
