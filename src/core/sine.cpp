// fjtune::sine and fjtune::cosine (include/fjtune/sine.hpp): SLEEF's deterministic double sin
// and cos, 3.5 ulp. On x86-64
// the 2-lane SSE2 form (the architecture's baseline, and the lowest latency of SLEEF's
// deterministic forms here); elsewhere the portable C form. Both return the same bits.
#include "fjtune/sine.hpp"

#include <sleef.h>

#if defined(__x86_64__)
#include <emmintrin.h>
#endif

namespace fjtune {

double sine(double x) noexcept {
#if defined(__x86_64__)
  return _mm_cvtsd_f64(Sleef_cinz_sind2_u35sse2(_mm_set_sd(x)));
#else
  return Sleef_cinz_sind1_u35purec(x);
#endif
}

double cosine(double x) noexcept {
#if defined(__x86_64__)
  return _mm_cvtsd_f64(Sleef_cinz_cosd2_u35sse2(_mm_set_sd(x)));
#else
  return Sleef_cinz_cosd1_u35purec(x);
#endif
}

}  // namespace fjtune
