"""Report layer: figures and pages built from results (never reads recordings)."""
