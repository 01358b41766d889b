"""Template models of walking (multi-mass-spring vertical stiffness after Zhao, Cao & Liao 2023, ...)."""
