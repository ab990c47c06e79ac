"""Linear stability: Routh–Hurwitz, verdicts, maps, exact boundaries, critical values, studies."""
