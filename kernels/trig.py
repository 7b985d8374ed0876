"""The inverse cosine on [0, 1] as an inline rational function.

For the overlap area's circular segment (eq. 37) of the interference pass, in place of
``ti.acos``, a call into the C library on the CPU backend (docs/performance.md, "The
dense phase"): a few multiplications, one division and at most one square root. The
rational approximation R(z) of (asin(x) - x) / x at z = x^2 <= 1/4 and the reduction
acos(x) = 2 asin(sqrt((1 - x) / 2)) for x > 1/2 are fdlibm's (Sun Microsystems 1993,
e_acos.c), here without its last correction term: within 2 ulp of the C library
on [0, 1], and within 1 ulp for all but about one argument in 10^4 (tests/test_trig.py).
"""

import taichi as ti

HALF_PI = 1.5707963267948966


@ti.func
def _r(z):
    """fdlibm's R(z) = (asin(x) - x) / x at z = x^2 <= 1/4."""
    p = z * (1.66666666666666657415e-01 + z * (-3.25565818622400915405e-01 + z * (
        2.01212532134862925881e-01 + z * (-4.00555345006794114027e-02 + z * (
            7.91534994289814532176e-04 + z * 3.47933107596021167570e-05)))))
    q = 1.0 + z * (-2.40339491173441421878e+00 + z * (2.02094576023350569471e+00 + z * (
        -6.88283971605453293030e-01 + z * 7.70381505559019352791e-02)))
    return p / q


@ti.func
def acos_unit(x):
    """acos(x) for 0 <= x <= 1."""
    out = 0.0
    if x > 0.5:
        z = 0.5 * (1.0 - x)
        s = ti.sqrt(z)
        out = 2.0 * (s + s * _r(z))
    else:
        out = HALF_PI - (x + x * _r(x * x))
    return out

