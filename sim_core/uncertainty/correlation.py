"""The correlation of some draw names: a Gaussian copula's matrix (sim_core.uncertainty.dispersions,
module docstring: Correlation)."""

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

__all__ = ["Correlation"]

SYMMETRY_TOL = 1e-12
PSD_TOL = 1e-10


class Correlation(BaseModel):
    """The correlation matrix of some draw names (a Gaussian copula, module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    variables: list[str] = Field(min_length=2, max_length=200)
    matrix: list[list[float]]

    @model_validator(mode="after")
    def _valid(self) -> "Correlation":
        n = len(self.variables)
        if len(set(self.variables)) != n:
            raise ValueError("correlation.variables must be unique")
        if len(self.matrix) != n or any(len(r) != n for r in self.matrix):
            raise ValueError(f"correlation.matrix must be {n} x {n} like correlation.variables")
        m = np.asarray(self.matrix, dtype=float)
        for i in range(n):
            if m[i, i] != 1.0:
                raise ValueError(f"correlation.matrix[{i}][{i}] must be 1, got {m[i, i]:g}")
            for j in range(n):
                if abs(m[i, j]) > 1.0:
                    raise ValueError(f"correlation.matrix[{i}][{j}]: |rho| > 1 ({m[i, j]:g})")
                if abs(m[i, j] - m[j, i]) > SYMMETRY_TOL:
                    raise ValueError(
                        f"correlation.matrix is not symmetric: [{i}][{j}] = {m[i, j]:g} but "
                        f"[{j}][{i}] = {m[j, i]:g}"
                    )
        lam = float(np.linalg.eigvalsh(m).min())
        if lam < -PSD_TOL:
            raise ValueError(
                f"correlation.matrix is not positive semi-definite (smallest eigenvalue "
                f"{lam:.3g}): no joint distribution has these correlations"
            )
        return self

    def factor(self) -> np.ndarray:
        """L with L L^T = the matrix (Cholesky, else from the eigen decomposition)."""
        m = np.asarray(self.matrix, dtype=float)
        try:
            return np.linalg.cholesky(m)
        except np.linalg.LinAlgError:
            lam, v = np.linalg.eigh(m)
            return v * np.sqrt(np.clip(lam, 0.0, None))
