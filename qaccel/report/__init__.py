"""report.json, report.md and metrics.json: each section's result type, its markdown and its metrics."""
