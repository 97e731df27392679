"""Statistics, figures and reports, computed from saved result tables only."""
