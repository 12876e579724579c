#pragma once
// CDPR_TARGET_CLONES("arch=x86-64-v3", "default"): one function compiled for several ISAs, chosen
// at load time (GCC's target_clones). Every clone gives the same bits (CMakeLists.txt: no implicit
// FMA contraction). Clang 14 supports neither clones of templates nor the arch= levels, so in the
// clang builds (ASan + UBSan with the fuzz targets, scripts/asan-build.sh; TSan) the functions are
// compiled once, for the baseline ISA. Under ThreadSanitizer they would be with GCC too: GCC
// instruments the clones' ifunc resolver, which the dynamic loader runs before the TSan runtime is
// up (a SIGSEGV at load).
#if defined(__clang__) || defined(__SANITIZE_THREAD__)
#define CDPR_TARGET_CLONES(...)
#else
#define CDPR_TARGET_CLONES(...) [[gnu::target_clones(__VA_ARGS__)]]
#endif

// CDPR_IVDEP before a lane loop: its iterations are independent (GCC's ivdep; clang's assume_safety).
// The platform's lane loops use it rather than `omp simd`: GCC 12 leaves an `omp simd` loop scalar when
// a struct temporary is bound to a reference in it (rollout/platform_rollout.cpp).
#if defined(__clang__)
#define CDPR_IVDEP _Pragma("clang loop vectorize(assume_safety)")
#else
#define CDPR_IVDEP _Pragma("GCC ivdep")
#endif
