// INCLINO_ALWAYS_INLINE: inlined even where the compiler's size heuristic would make a call (the
// per-sample functions the device's pipeline calls).
#pragma once

#if defined(__GNUC__)
#define INCLINO_ALWAYS_INLINE [[gnu::always_inline]] inline
#else
#define INCLINO_ALWAYS_INLINE inline
#endif
