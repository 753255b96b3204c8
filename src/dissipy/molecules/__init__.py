"""Fine-grained reference engine: flexible molecules (harmonic bonds and angles, Lennard-Jones
between sites of different molecules) and molecule-level observables, for parametrizing DPDE."""
