r"""Each pseudo-inverse as the least-squares problem it solves: objective, QP and closed form.

========================  ===========================================  ==========================
variant                   objective                                    closed form
========================  ===========================================  ==========================
MoorePenrose, fat J       min ½‖θ̇‖² s.t. Jθ̇ = ξ                        Jᵀ(JJᵀ)⁻¹ξ
MoorePenrose, tall J      min ½‖Jθ̇ − ξ‖²                              (JᵀJ)⁻¹Jᵀξ
MoorePenrose, square J    Jθ̇ = ξ                                      J⁻¹ξ
Damped(ρ)                 min ½‖ξ − Jθ̇‖² + ½ρ²‖θ̇‖²                    Jᵀ(JJᵀ + ρ²I)⁻¹ξ
Weighted(W)               min ½θ̇ᵀWθ̇ s.t. Jθ̇ = ξ                        W⁻¹Jᵀ(JW⁻¹Jᵀ)⁻¹ξ
DampedWeighted(W, ρ)      min ½‖ξ − Jθ̇‖² + ½ρ²θ̇ᵀWθ̇                   W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²I)⁻¹ξ
AdaptiveDamped(ρ_max, ε)  Damped with ρ² = ρ_max²(1 − σ_min²/ε²)₊        Jᵀ(JJᵀ + ρ(J)²I)⁻¹ξ
========================  ===========================================  ==========================

J may be any m×n Jacobian, body (g⁻¹ġ = J^b θ̇) or spatial (ġg⁻¹ = J^s θ̇), with ξ in the same
frame. The damped variants accept a task-space weight W_x (KDL's weighted damped least squares):
the residual becomes ‖ξ − Jθ̇‖²_{W_x} and the closed form W⁻¹Jᵀ(JW⁻¹Jᵀ + ρ²W_x⁻¹)⁻¹ξ.

The contract a variant meets is :class:`Variant` (:mod:`qprr.variants.base`); :func:`register`
makes a new one known by name.
"""

from __future__ import annotations

from collections.abc import Callable

from qprr.errors import InputError
from qprr.validation import check_spd
from qprr.variants.adaptive import AdaptiveDamped, adaptive_rho
from qprr.variants.base import QP, Variant, restricted_by_substitution
from qprr.variants.damped import Damped, DampedWeighted, check_rho
from qprr.variants.weighted import DEFAULT_RCOND, MoorePenrose, Weighted

#: Variants by name: ``VARIANTS[name](n=..., rho=...)`` builds one for an n-joint arm (the
#: factories take the keywords they need and ignore the others).
VARIANTS: dict[str, Callable[..., Variant]] = {}


def register(name: str, factory: Callable[..., Variant]) -> Callable[..., Variant]:
    """Make a variant known by ``name`` (for ``qprr compare`` and the CLI).

    Args:
        name: The name (``"adaptive_damped"``).
        factory: ``factory(*, n, rho, **_) -> Variant``; a variant class whose constructor
            takes none of those also works if wrapped (``lambda **_: MyVariant()``).

    Returns:
        ``factory``, so that ``register`` can decorate it.
    """
    if not isinstance(name, str) or not name:
        raise InputError("name", f"a variant name is a non-empty string, got {name!r}.")
    VARIANTS[name] = factory
    return factory


def make(name: str, **kwargs: object) -> Variant:
    """The registered variant ``name`` built with ``kwargs`` (InputError for an unknown name)."""
    if name not in VARIANTS:
        raise InputError("variant", f"unknown variant {name!r}; known: {sorted(VARIANTS)}.")
    return VARIANTS[name](**kwargs)


register("moore_penrose", lambda **_: MoorePenrose())
register("damped", lambda *, rho=0.05, **_: Damped(rho=rho))
# (a list W is what the dataclasses accept: check_spd in __post_init__ makes it an array)
register("weighted", lambda *, n, W=None, **_: Weighted(
    W=[1.0] * n if W is None else W))  # type: ignore[arg-type]
register("damped_weighted",
         lambda *, n, rho=0.05, W=None, **_: DampedWeighted(
             W=[1.0] * n if W is None else W, rho=rho))  # type: ignore[arg-type]
# ε = 2ρ_max: below ρ_max < ε/√2, where the gain bound is 1/(2ρ_max√(1 − ρ_max²/ε²)).
register("adaptive_damped", lambda *, rho=0.05, threshold=None, **_: AdaptiveDamped(
    rho, 2.0 * rho if threshold is None else threshold))

__all__ = [
    "DEFAULT_RCOND",
    "QP",
    "VARIANTS",
    "AdaptiveDamped",
    "Damped",
    "DampedWeighted",
    "MoorePenrose",
    "Variant",
    "Weighted",
    "adaptive_rho",
    "check_rho",
    "check_spd",
    "make",
    "register",
    "restricted_by_substitution",
]
