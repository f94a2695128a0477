// Whether this test binary runs under AddressSanitizer (scripts/sanitize.sh builds the unit tests
// with clang, -fsanitize=address,undefined, at -O1: the leg-space limiter's Newton steps run about
// ten times slower there). The longest hostile streams are shortened under it by
// kSanitizedStreamDivisor: ASan looks for memory errors, which every path of a stream reaches in its
// first few hundred samples as well as in its last; the main suite runs the full streams.
#pragma once

namespace otolith::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif

inline constexpr int kSanitizedStreamDivisor = kUnderAddressSanitizer ? 4 : 1;

}  // namespace otolith::testing
