/* The core's f32 FMA ceiling, the bound on any single-threaded train step: 12 independent
 * chains of 16-wide (AVX-512) or 8-wide (AVX2) fused multiply-adds, so latency is hidden and
 * only throughput counts. Built by ./scripts/bench train with gcc -O2 -march=native.
 * Prints one JSON line: {"peak_gflops": ...}. */
#include <immintrin.h>
#include <stdio.h>
#include <time.h>

#if defined(__AVX512F__)
typedef __m512 vec;
#define W 16
#define SET1 _mm512_set1_ps
#define FMA _mm512_fmadd_ps
#define ADD _mm512_add_ps
static float first(vec v) { return _mm512_cvtss_f32(v); }
#else
typedef __m256 vec;
#define W 8
#define SET1 _mm256_set1_ps
#define FMA _mm256_fmadd_ps
#define ADD _mm256_add_ps
static float first(vec v) { return _mm256_cvtss_f32(v); }
#endif

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* Twelve named accumulators: an array would be kept in memory by the compiler. */
#define CH(X) X(0) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11)
#define DECL(c) vec a##c = SET1(1.0f + c * 1e-3f);
#define STEP(c) a##c = FMA(a##c, m, k);
#define KEEP(c) __asm__ volatile("" : "+v"(a##c));
#define SUM(c) s = ADD(s, a##c);

int main(void) {
    const long iters = 200000000L / W;
    double best = 0;
    for (int rep = 0; rep < 5; rep++) {
        CH(DECL)
        vec m = SET1(0.999999f), k = SET1(1e-7f);
        double t = now();
        for (long i = 0; i < iters; i++) {
            CH(STEP)
            CH(KEEP)
        }
        double dt = now() - t;
        vec s = SET1(0.0f);
        CH(SUM)
        double gflops = 2.0 * W * 12 * iters / dt / 1e9;
        if (gflops > best) best = gflops;
        if (first(s) == 12345.0f) printf("#");
    }
    printf("{\"vector_width\": %d, \"peak_gflops\": %.1f}\n", W, best);
    return 0;
}
