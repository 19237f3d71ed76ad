"""Elementary functions in plain float64 arithmetic, so that every x86-64 CPU computes the same bits.

Why not ``math.sin`` and friends: in a numba kernel they call the C library's, and glibc picks one of several
builds of each at load time (an FMA build on CPUs that have FMA, an SSE2 one elsewhere). Those builds round
differently on about one input in a thousand (measured: exp, sin, cos, atan2 and pow differ on 130-180 of
200,000 random arguments when ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`` forces the SSE2 build), and one
differing bit in a robot's heading or an action's probability sends a training run elsewhere. numpy's ufuncs
likewise have SIMD builds per CPU (``np.exp`` on float32 differs under ``NPY_DISABLE_CPU_FEATURES=X86_V3``).

These are fdlibm's algorithms (Sun's freely distributable libm, the one Java's ``StrictMath`` specifies), which
use only +, -, *, / and sqrt, each rounded by IEEE 754 the same way on every CPU. numba does not contract a
multiply and an add into an FMA unless fastmath is asked for, and nothing here asks. Each is within 1 ulp of
the correctly rounded value over the arguments the simulator and the learner pass
(``tests/arenas/test_portable_math.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types, vectorize
from numba.extending import intrinsic

from lifelong.numerics.numpy_math import hypot_array  # noqa: F401  (pm.hypot_array, as before)


@intrinsic
def _bits(typingctx, x):
    """A float64's IEEE 754 bits as an int64 (a reinterpretation, no conversion)."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))
    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, i):
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))
    return types.float64(types.int64), codegen

_LN2_HI = 6.93147180369123816490e-01  # ln 2 in two parts: k * _LN2_HI is exact for |k| < 2**11
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00
_EXP_P1 = 1.66666666666666019037e-01
_EXP_P2 = -2.77777777770155933842e-03
_EXP_P3 = 6.61375632143793436117e-05
_EXP_P4 = -1.65339022054652515390e-06
_EXP_P5 = 4.13813679705723846039e-08


@njit(cache=True, inline="always", error_model="numpy")
def exp(x: float) -> float:
    """e**x (fdlibm ``e_exp.c``): x = k ln2 + r with |r| <= ln2 / 2, a rational approximation of e**r."""
    if x != x:
        return x
    if x > 709.782712893383973096:
        return math.inf
    if x < -745.13321910194110842:
        return 0.0
    k = math.floor(x * _INV_LN2 + 0.5)
    hi = x - k * _LN2_HI
    lo = k * _LN2_LO
    r = hi - lo
    t = r * r
    c = r - t * (_EXP_P1 + t * (_EXP_P2 + t * (_EXP_P3 + t * (_EXP_P4 + t * _EXP_P5))))
    y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi)
    n = int(k)
    if -1022 <= n <= 1023:
        return y * _from_bits((n + 1023) << 52)  # exact: 2**n built from its bits
    return math.ldexp(y, n)


_LG1 = 6.666666666666735130e-01
_LG2 = 3.999999999940941908e-01
_LG3 = 2.857142874366239149e-01
_LG4 = 2.222219843214978396e-01
_LG5 = 1.818357216161805012e-01
_LG6 = 1.531383769920937332e-01
_LG7 = 1.479819860511658591e-01
_SQRT_HALF = 0.70710678118654752440


@njit(cache=True, inline="always", error_model="numpy")
def log(x: float) -> float:
    """The natural logarithm (fdlibm ``e_log.c``): x = 2**e m with m in [sqrt(1/2), sqrt(2)), then a series in
    s = (m - 1) / (m + 1)."""
    if x != x or x == math.inf:
        return x
    if x < 0.0:
        return math.nan
    if x == 0.0:
        return -math.inf
    if x >= 2.2250738585072014e-308:  # normal: exponent and mantissa from the bits, m in [1, 2)
        bits = _bits(x)
        e = (bits >> 52) - 1023
        m = _from_bits((bits & 0xFFFFFFFFFFFFF) | 0x3FF0000000000000)
    else:
        m, e = math.frexp(x)
        m *= 2.0
        e -= 1
    if m >= 2.0 * _SQRT_HALF:  # m in [sqrt(1/2), sqrt(2))
        m *= 0.5
        e += 1
    f = m - 1.0
    s = f / (2.0 + f)
    z = s * s
    w = z * z
    r = z * (_LG1 + w * (_LG3 + w * (_LG5 + w * _LG7))) + w * (_LG2 + w * (_LG4 + w * _LG6))
    hfsq = 0.5 * f * f
    return e * _LN2_HI - ((hfsq - (s * (hfsq + r) + e * _LN2_LO)) - f)


_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00  # pi/2 in three parts (fdlibm e_rem_pio2.c)
_PIO2_1T = 6.07710050650619224932e-11
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_2T = 2.02226624879595063154e-21
_PIO2_3 = 2.02226624871116645580e-21
_PIO2_3T = 8.47842766036889956997e-32


@njit(cache=True, inline="always", error_model="numpy")
def _kernel_sin(x: float, y: float) -> float:
    """sin(x + y) for |x| <= pi/4, y the tail of the reduced argument."""
    z = x * x
    v = z * x
    r = _S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))
    return x - ((z * (0.5 * y - v * r) - y) - v * _S1)


@njit(cache=True, inline="always", error_model="numpy")
def _kernel_cos(x: float, y: float) -> float:
    """cos(x + y) for |x| <= pi/4."""
    z = x * x
    r = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    return w + (((1.0 - w) - hz) + (z * r - x * y))


@njit(cache=True, inline="always", error_model="numpy")
def _reduce(x: float) -> tuple[int, float, float]:
    """x = n pi/2 + (y0 + y1), |y0 + y1| <= pi/4 (Cody-Waite with pi/2 in three parts; exact enough for
    |x| < 2**19 pi/2, far beyond any heading)."""
    n = math.floor(x * _INV_PIO2 + 0.5)
    r = x - n * _PIO2_1
    w = n * _PIO2_1T
    y0 = r - w
    t = r
    w = n * _PIO2_2
    r = t - w
    w = n * _PIO2_2T - ((t - r) - w)
    y0 = r - w
    t = r
    w = n * _PIO2_3
    r = t - w
    w = n * _PIO2_3T - ((t - r) - w)
    y0 = r - w
    y1 = (r - y0) - w
    return int(n) & 3, y0, y1


@njit(cache=True, inline="always", error_model="numpy")
def sin(x: float) -> float:
    if x != x or x == math.inf or x == -math.inf:
        return math.nan
    if -7.85398163397448278999e-01 <= x <= 7.85398163397448278999e-01:
        return _kernel_sin(x, 0.0)
    quadrant, y0, y1 = _reduce(x)
    if quadrant == 0:
        return _kernel_sin(y0, y1)
    if quadrant == 1:
        return _kernel_cos(y0, y1)
    if quadrant == 2:
        return -_kernel_sin(y0, y1)
    return -_kernel_cos(y0, y1)


@njit(cache=True, inline="always", error_model="numpy")
def cos(x: float) -> float:
    if x != x or x == math.inf or x == -math.inf:
        return math.nan
    if -7.85398163397448278999e-01 <= x <= 7.85398163397448278999e-01:
        return _kernel_cos(x, 0.0)
    quadrant, y0, y1 = _reduce(x)
    if quadrant == 0:
        return _kernel_cos(y0, y1)
    if quadrant == 1:
        return -_kernel_sin(y0, y1)
    if quadrant == 2:
        return -_kernel_cos(y0, y1)
    return _kernel_sin(y0, y1)


_ATAN_HI = (4.63647609000806093515e-01, 7.85398163397448278999e-01, 9.82793723247329054082e-01,
            1.57079632679489655800e+00)
_ATAN_LO = (2.26987774529616870924e-17, 3.06161699786838301793e-17, 1.39033110312309984516e-17,
            6.12323399573676603587e-17)
_AT0 = 3.33333333333329318027e-01
_AT1 = -1.99999999998764832476e-01
_AT2 = 1.42857142725034663711e-01
_AT3 = -1.11111104054623557880e-01
_AT4 = 9.09088713343650656196e-02
_AT5 = -7.69187620504482999495e-02
_AT6 = 6.66107313738753120669e-02
_AT7 = -5.83357013379057348645e-02
_AT8 = 4.97687799461593236017e-02
_AT9 = -3.65315727442169155270e-02
_AT10 = 1.62858201153657823623e-02


@njit(cache=True, inline="always", error_model="numpy")
def atan(x: float) -> float:
    """The arc tangent (fdlibm ``s_atan.c``): reduced to |t| < 7/16 around one of four break points."""
    if x != x:
        return x
    ax = abs(x)
    if ax >= 7.378697629483821e19:  # 2**66
        return math.copysign(_ATAN_HI[3] + _ATAN_LO[3], x)
    if ax < 0.4375:
        if ax < 3.725290298461914e-09:  # 2**-28
            return x
        z = x * x
        w = z * z
        s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
        s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
        return x - x * (s1 + s2)
    if ax < 1.1875:
        if ax < 0.6875:
            i, t = 0, (2.0 * ax - 1.0) / (2.0 + ax)
        else:
            i, t = 1, (ax - 1.0) / (ax + 1.0)
    elif ax < 2.4375:
        i, t = 2, (ax - 1.5) / (1.0 + 1.5 * ax)
    else:
        i, t = 3, -1.0 / ax
    z = t * t
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    result = _ATAN_HI[i] - ((t * (s1 + s2) - _ATAN_LO[i]) - t)
    return -result if x < 0 else result


_PI = 3.1415926535897931160e+00
_PI_LO = 1.2246467991473531772e-16
_PI_O_2 = 1.5707963267948965580e+00
_PI_O_4 = 7.8539816339744827900e-01


@njit(cache=True, inline="always", error_model="numpy")
def atan2(y: float, x: float) -> float:
    """The angle of (x, y) in [-pi, pi] (fdlibm ``e_atan2.c``, its special cases included)."""
    if x != x or y != y:
        return x + y
    if x == 1.0:
        return atan(y)
    if y == 0.0:
        return y if math.copysign(1.0, x) > 0 else math.copysign(_PI, y)
    if x == 0.0:
        return math.copysign(_PI_O_2, y)
    if x == math.inf or x == -math.inf:
        if y == math.inf or y == -math.inf:
            return math.copysign(_PI_O_4 if x > 0 else 3.0 * _PI_O_4, y)
        return math.copysign(0.0, y) if x > 0 else math.copysign(_PI, y)
    if y == math.inf or y == -math.inf:
        return math.copysign(_PI_O_2, y)
    z = atan(abs(y / x))
    if x > 0:
        return z if y > 0 else -z
    return _PI - (z - _PI_LO) if y > 0 else (z - _PI_LO) - _PI


@njit(cache=True, inline="always", error_model="numpy")
def asin(x: float) -> float:
    """The arc sine, as atan2(x, sqrt(1 - x^2)) (sqrt is exact in IEEE 754)."""
    if x != x or x > 1.0 or x < -1.0:
        return math.nan
    return atan2(x, math.sqrt((1.0 - x) * (1.0 + x)))


@njit(cache=True, inline="always", error_model="numpy")
def hypot(x: float, y: float) -> float:
    """sqrt(x^2 + y^2), without the C library's scaling (no argument here comes near overflow)."""
    return math.sqrt(x * x + y * y)


@njit(cache=True, inline="always", error_model="numpy")
def tanh(x: float) -> float:
    """The hyperbolic tangent: Lambert's continued fraction near 0 (where 1 - e**-2x would cancel), through
    :func:`exp` elsewhere."""
    ax = abs(x)
    if ax > 22.0:
        return math.copysign(1.0, x)
    if ax < 0.625:
        x2 = x * x
        f = 27.0
        for k in range(12, -1, -1):
            f = (2 * k + 1) + x2 / f
        return x / f
    t = exp(-2.0 * ax)
    return math.copysign((1.0 - t) / (1.0 + t), x)


@njit(cache=True, inline="always", error_model="numpy")
def power(base: float, n: int) -> float:
    """base**n for an integer n >= 0, by repeated squaring (the C library's pow rounds differently per CPU)."""
    result, square = 1.0, base
    while n > 0:
        if n & 1:
            result *= square
        square *= square
        n >>= 1
    return result


# --- the same over arrays, for the numpy code of rewards, evaluation and the learner's Gaussian head ---------

def _exp_array(x):
    return exp(x)


def _log_array(x):
    return log(x)


def _cos_array(x):
    return cos(x)


def _sin_array(x):
    return sin(x)


def _tanh_array(x):
    return tanh(x)


def _atan2_array(y, x):
    return atan2(y, x)


_ARRAY_VERSIONS = {
    "exp_array": ("float64(float64)", _exp_array),
    "log_array": ("float64(float64)", _log_array),
    "cos_array": ("float64(float64)", _cos_array),
    "sin_array": ("float64(float64)", _sin_array),
    "tanh_array": ("float64(float64)", _tanh_array),
    "atan2_array": ("float64(float64, float64)", _atan2_array),
}


def _ufunc(name: str):
    signature, scalar = _ARRAY_VERSIONS[name]
    built = vectorize([signature], cache=True)(scalar)
    globals()[name] = built  # later lookups find it without coming here
    return built


def __getattr__(name: str):
    """``exp_array`` and the others are numba ufuncs built on first use: building one takes about 50 ms even
    from numba's cache, and many processes (a CLI command that only reads the knowledge base) need none."""
    if name in _ARRAY_VERSIONS:
        return _ufunc(name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def standard_normal(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """N(0, 1) draws by Box-Muller from ``rng.random()``: numpy's own ``standard_normal`` calls the C
    library's exp and log on its rare slow path, whose bits differ between CPUs (see the module's docstring)."""
    n = int(np.prod(shape))
    u = rng.random((n + 1) // 2 * 2).reshape(2, -1)
    log_array, cos_array, sin_array = (globals().get(name) or _ufunc(name) for name in ("log_array", "cos_array",
                                                                                         "sin_array"))
    radius = np.sqrt(-2.0 * log_array(1.0 - u[0]))  # 1 - u lies in (0, 1]: log never sees 0
    angle = (2.0 * math.pi) * u[1]
    return np.concatenate((radius * cos_array(angle), radius * sin_array(angle)))[:n].reshape(shape)
