// Process-wide settings reenact needs on this kind of machine, applied once at the top of main().
#pragma once

#include <string>

namespace reenact::pipeline {

// Keeps freed heap memory instead of returning it to the OS, and takes big buffers from the heap
// too, never from fresh mmaps (page faults on fresh buffers cost
// up to 100x a reuse on these VMs), sets torch's and OpenCV's thread counts (threads <= 0: all
// cores) and logs which BLAS libtorch got. Returns the thread count applied.
int apply_process_settings(int threads);

// Part of the above; must run before the first torch operation, since ATen reads it once. ATen's
// vectorised kernels (elementwise ops, pixel shuffle, ...) are built for AVX2 and AVX-512, and
// Debian's libtorch 1.13 runs the AVX2 ones on AVX-512 CPUs too; there this selects AVX-512
// (ATEN_CPU_CAPABILITY=avx512) unless ATEN_CPU_CAPABILITY is set already. Measured
// (bench/appearance_bench, Xeon with AMX, 2 threads): ELU on 32x256² bf16 1.54 -> 1.06 ms, the
// 256² bf16 render at batch 8 10.3 -> 12.8 frames/s (README, Benchmarks). Returns the capability chosen.
const char* select_cpu_kernels();

// The vectorised kernels ATen runs, as it says ("AVX512", "AVX2", ...); fixes them, so after the above.
std::string aten_cpu_kernels();

// Called by the commands that run models, before they start: when other processes keep cores
// busy, torch's spinning OpenMP threads would stall each other (measured: `reenact pose` on 150
// frames of the 720p walk with both cores busy, 23.6 s with 2 threads, 4.4 s with 1). With the
// default thread count (no --threads) it lowers torch's and OpenCV's threads to the cores left
// free (at least 1) and says so; with an explicit --threads it only warns.
void fit_threads_to_load();

// "OpenBLAS 0.3.21 ... (OpenMP)", or a description of the reference BLAS that was found instead.
const char* loaded_blas();

}  // namespace reenact::pipeline
