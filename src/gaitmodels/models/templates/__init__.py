"""B-SLIP and VPP walking templates (Kelly & Wensing 2024): CasADi dynamics, forward simulation, periodic gaits."""
