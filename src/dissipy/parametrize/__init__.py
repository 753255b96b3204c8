"""Parametrizing DPDE from a finer model: state law from normal modes, effective pair
potential by force matching, fluctuation magnitude sigma and conductivity kappa from
relaxation times (lecture, "Parametrization of DPDE")."""
