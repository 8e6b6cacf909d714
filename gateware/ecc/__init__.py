"""Memory codes in gateware (docs/spec.md section 10): the encoders and decoders, and the status a coded top reports."""
