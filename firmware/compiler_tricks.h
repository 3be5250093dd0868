// Compiler- and target-specific tricks of the flight-control cores (firmware/fixed_core.cpp,
// firmware/float_core.cpp, firmware/mixer_core.h), in one place: each GCC extension and register
// or memory barrier the cores use, why it is there, and what it is worth.
//
// The fixed-point step is tuned for instruction counts with arm-none-eabi-gcc 12.2 -O2 on the
// Cortex-M0 (Thumb-1: 8 low registers, load offsets of 5 bits) and the Cortex-M4F (Thumb-2).
//
// "Measured" below: instructions of one control step with the trick -> without it (that macro
// replaced by its fallback, everything else unchanged), from `ninja -C build
// hoverlab_firmware_bench` (bench/firmware_bench.sh: QEMU, one executed instruction per log line;
// the default dji-f450 headers; 2026-12-17), written LQR/PD/PID hover steps/LQR upset step, for
// M0 q15 (Cortex-M0, Q15), M4F q15 (Cortex-M4F, Q15) and M0 q31 (Cortex-M0, Q31). With every trick:
//   M0 q15 730/921/925/3389, M4F q15 593/860/863/2002, M0 q31 4949/4550/4548/12680;
// without any (-DHL_NO_COMPILER_TRICKS):
//   M0 q15 2009/1425/1430/4573, M4F q15 1521/879/882/2787, M0 q31 5046/4699/4697/12551.
// The float core uses HL_NOINLINE, HL_COLD, HL_ALWAYS_INLINE (the mixer), HL_UNROLL and
// HL_COPY_BYTES the same way; its images (m4f float, m0 soft float) are measured by the same bench.
// No trick changes a value the core computes: the host self-tests print the same bits with
// -DHL_NO_COMPILER_TRICKS, and the images match the host (tests/firmware, QEMU).
//
// Portable fallback: a compiler that does not define __GNUC__ (GCC and Clang do), or any compiler
// given -DHL_NO_COMPILER_TRICKS, gets plain C++17: no attributes, no pragmas, no inline assembly,
// memcpy from <string.h>. The barriers act only on Thumb-1 (HL_TARGET_THUMB1); on every other
// target they are nothing.
//
// Not here: the libm functions a freestanding core cannot call (isfinite, isnan, fabsf, signbit:
// GCC's and Clang's builtins, wrapped in firmware/core_math.h and core_dimensions.h), build
// flags (the Cortex-M0 register-allocator flags -fira-algorithm=priority -fira-region=one, firmware/targets/targets.cmake HOVERLAB_TUNE_m0; -ffp-contract=off in every
// firmware build, so that host and target round alike) and `#pragma GCC diagnostic`, which
// changes warnings, not code.
#pragma once

#if defined(__GNUC__) && !defined(HL_NO_COMPILER_TRICKS)
#define HL_COMPILER_TRICKS 1
#else
#define HL_COMPILER_TRICKS 0
#endif

// The target, not a trick: Thumb-1 only (Cortex-M0/M0+/M1; GCC's and Arm's ACLE macros). The
// core's structure follows it too (the mixer and the PID step out of line, the PID axes unrolled).
#if (defined(__thumb__) && !defined(__thumb2__)) || (defined(__ARM_ARCH_ISA_THUMB) && __ARM_ARCH_ISA_THUMB == 1)
#define HL_TARGET_THUMB1 1
#else
#define HL_TARGET_THUMB1 0
#endif

#if HL_COMPILER_TRICKS

// HL_ALWAYS_INLINE: inline this function or lambda wherever it is called, whatever GCC's size
// estimate: the step's helpers and loop bodies, so that unrolled loops get constant indices, masks
// and shifts and values stay in registers across what would be calls.
// Measured: M0 q15 739/1001/1004/3414, M4F q15 589/849/852/1981, M0 q31 4960/4580/4577/12654.
// On the M4F GCC's own choices are 4 to 21 instructions shorter; kept for the M0.
#define HL_ALWAYS_INLINE __attribute__((always_inline))

// HL_NOINLINE: keep this function a call: one copy of a long path (the desaturating mixer, the
// Q31 64-bit command and restoring division, the Q15 PID step and mixer on the M0) whose registers
// do not crowd the step's fast path.
// Measured: M0 q15 728/923/927/3398 (flash 10620 -> 11328 B), M4F q15 627/878/881/1876,
// M0 q31 4991/4619/4617/12470.
#define HL_NOINLINE __attribute__((noinline))

// HL_COLD: rarely run (init, the guarantees, the Q31 disarmed/failsafe path): optimised for size
// and laid out away from the step.
// Measured: M0 q15 and M4F q15 unchanged (flash 10620 -> 11024 B and 9142 -> 9220 B),
// M0 q31 4982/4548/4546/12713.
#define HL_COLD __attribute__((cold))

// HL_UNLIKELY(x): x is rarely true (an LQR commit with a saturated output): that code is laid out
// off the fall-through path.
// Measured: M0 q15 727/921/925/3357 (3 and 32 shorter without it), M4F q15 593/862/865/2012,
// M0 q31 unchanged.
#define HL_UNLIKELY(x) __builtin_expect((x), 0)

// HL_UNROLL(n): unroll the next loop n times (1: keep it rolled). Q15 loops are unrolled (32-bit
// products of a few instructions; masks and indices become constants), Q31 loops stay rolled (a
// 64-bit multiply-add is long on the Cortex-M0: unrolled it costs flash, not time).
// Measured: M0 q15 1961/1353/1361/4556 (flash 10620 -> 8460 B), M4F q15 1474/868/871/2922,
// M0 q31 4965/4550/4548/12696.
#define HL_PRAGMA(text) _Pragma(#text)
#define HL_UNROLL(n) HL_PRAGMA(GCC unroll n)

// HL_COPY_BYTES(to, from, n): memcpy inline; -ffreestanding makes memcpy an external call (the step
// reads its four saturation signs as one word and armed/failsafe as one halfword with it).
// Measured (newlib's memcpy instead): M0 q15 767/957/961/3426, M4F q15 608/886/889/2023,
// M0 q31 4990/4589/4587/12720.
#define HL_COPY_BYTES(to, from, n) __builtin_memcpy((to), (from), (n))

#else  // portable fallback

#include <string.h>

#define HL_ALWAYS_INLINE
#define HL_NOINLINE
#define HL_COLD
#define HL_UNLIKELY(x) (x)
#define HL_UNROLL(n)
#define HL_COPY_BYTES(to, from, n) memcpy((to), (from), (n))

#endif  // HL_COMPILER_TRICKS

// HL_IN_LOW_REGISTER(x): x (an lvalue, a pointer or an integer) held in a low register from here
// on, its value hidden from the optimiser by an empty asm that "changes" it. OpaqueBase
// (fixed_core.cpp) hides base pointers with it: GCC 12 otherwise folds a pointer back into
// base + offset and re-derives every field address from the config's base, ~3 instructions for a
// load the 5-bit offset does not reach; hidden, the pointer stays in a register and each field is
// one load at a small offset. Uses: the mixer's rotor record (advanced one record a rotor) and
// curve record, and the LQR table anchors (TableBases: bases at compile-time offsets into
// hl_qconfig, offsetof + HL_THUMB1_LOAD_REACH).
// Measured (every use): M0 q15 758/951/955/3373; M4F q15 and M0 q31 unchanged.
// The table anchors alone (HL_THUMB1_LOAD_REACH 4095: no anchor): M0 q15 728/921/925/3367,
// M4F q15 593/862/865/2002, M0 q31 unchanged. With today's LQR tables they cost the M0 Q15 LQR
// step 2 instructions and its upset 22; kept here (this change moves code, it does not retune).
//
// HL_IN_LOW_REGISTERS(a, b): the same for two values. The LQR errors and the PID demand keep
// SaturateQ15's two constants in registers with it; GCC 12 otherwise reloads them from the
// literal pool at the saturations.
// Measured: M0 q15 732/954/957/3424, M0 q31 4949/4578/4576/12680, M4F q15 unchanged.
//
// HL_RELOAD_FROM_MEMORY(): a compiler barrier (memory may have changed; no instruction), so that
// values loaded before are loaded again after. The mixer's fast path reloads the demand v for each
// rotor with it instead of holding its 4 words in 4 of the 8 low registers.
// Measured: M0 q15 767/958/962/3414; M4F q15 and M0 q31 unchanged.
//
// All three act on Thumb-1 only: on a Cortex-M4F they measured nothing, and elsewhere GCC has
// registers to spare.
#if HL_COMPILER_TRICKS && HL_TARGET_THUMB1
#define HL_IN_LOW_REGISTER(x) __asm__("" : "+l"(x))
#define HL_IN_LOW_REGISTERS(a, b) __asm__("" : "+l"(a), "+l"(b))
#define HL_RELOAD_FROM_MEMORY() __asm__("" : : : "memory")
#else
#define HL_IN_LOW_REGISTER(x) ((void)0)
#define HL_IN_LOW_REGISTERS(a, b) ((void)0)
#define HL_RELOAD_FROM_MEMORY() ((void)0)
#endif

// A Thumb-1 word load (LDR Rt, [Rn, #imm]) reaches imm = 0..124 bytes past its base register: the
// spacing of the LQR table anchors.
#define HL_THUMB1_LOAD_REACH 124

// Byte order (the saturation word holds saturation[0] in its low byte): GCC's and Clang's macro,
// else Arm's ACLE, else little endian (x86, Arm without __ARM_BIG_ENDIAN).
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__)
#define HL_LITTLE_ENDIAN (__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__)
#elif defined(__ARM_BIG_ENDIAN)
#define HL_LITTLE_ENDIAN 0
#else
#define HL_LITTLE_ENDIAN 1
#endif
