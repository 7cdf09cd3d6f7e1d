/* The float semantics of CPython and numpy that control.batched relies on, in C: numpy's
 * NaN-propagating max/min/clip, the scalar wrap_angle's two fmods, math.hypot's algorithm,
 * and pow kept for x ** 2. Static inline, no state; included by _autopilot.c. */
#ifndef UUV_PY_MATH_H
#define UUV_PY_MATH_H

#include <float.h>
#include <math.h>

static const double PI_ = 3.141592653589793, TWO_PI = 6.283185307179586;
static const double HALF_PI = 1.5707963267948966, VELTKAMP = 134217729.0;

/* Python's x ** 2 is libm pow, which GCC would fold to x * x (not always the same bits):
 * the exponent is read through a volatile so that pow is called. */
static volatile double TWO = 2.0;

static inline double np_max(double x, double lo) { return isnan(x) ? x : (x > lo ? x : lo); }
static inline double np_min(double x, double hi) { return isnan(x) ? x : (x < hi ? x : hi); }
static inline double np_clip(double x, double lo, double hi) { return np_min(np_max(x, lo), hi); }
static inline double py_clamp(double x, double lim) { return x > lim ? lim : (x < -lim ? -lim : x); }

static inline double wrap(double a) {
  if (a >= -PI_ && a < PI_) return a;
  return fmod(fmod(a + PI_, TWO_PI) + TWO_PI, TWO_PI) - PI_;
}

static inline void two_product(double a, double b, double *p, double *err) {
  double t, a_hi, a_lo, b_hi, b_lo;
  *p = a * b;
  t = VELTKAMP * a;
  a_hi = t - (t - a);
  a_lo = a - a_hi;
  t = VELTKAMP * b;
  b_hi = t - (t - b);
  b_lo = b - b_hi;
  *err = a_lo * b_lo - (((*p - a_hi * b_hi) - a_lo * b_hi) - a_hi * b_lo);
}

/* math.hypot(x, y): CPython's vector_norm for two coordinates. */
static double py_hypot(double x, double y) {
  double v[2] = {fabs(x), fabs(y)};
  int found_nan = isnan(v[0]) || isnan(v[1]);
  double max = 0.0;
  for (int i = 0; i < 2; i++)
    if (v[i] > max) max = v[i];
  for (;;) {
    if (isinf(max)) return max;
    if (found_nan) return NAN;
    if (max == 0.0) return max;
    int max_e;
    frexp(max, &max_e);
    if (max_e < -1023) { /* subnormal: rescale, as CPython does */
      v[0] /= DBL_MIN;
      v[1] /= DBL_MIN;
      return DBL_MIN * py_hypot(v[0], v[1]);
    }
    double scale = ldexp(1.0, -max_e), csum = 1.0, frac1 = 0.0, frac2 = 0.0, hi, lo, s;
    for (int i = 0; i < 2; i++) {
      double t = v[i] * scale;
      two_product(t, t, &hi, &lo);
      s = csum + hi;
      frac2 += (csum - s) + hi;
      csum = s;
      frac1 += lo;
    }
    double h = sqrt(csum - 1.0 + (frac1 + frac2));
    two_product(-h, h, &hi, &lo);
    s = csum + hi;
    frac2 += (csum - s) + hi;
    csum = s;
    frac1 += lo;
    double corr = csum - 1.0 + (frac1 + frac2);
    h += corr / (2.0 * h);
    return h / scale;
  }
}

#endif
