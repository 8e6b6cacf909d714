"""The verilator backend: generated Verilog compiled by Verilator, once per design."""
