// AllocationLimit: while one is alive, torch's CPU allocations made by this thread may add up to at
// most `bytes`; past that, the allocation throws c10::Error. For building the networks of a model
// file from the options the file states: a file of S bytes cannot hold weights for more than S, so
// options that ask for more (a damaged or hostile file: found by fuzzing, a latent size of 5 376
// allocated 1.2 GB before the weights were compared) fail at once instead of exhausting memory.
// Header-only: used by the torch stages (behavior, appearance), not by io itself.
//   { io::AllocationLimit cap(2 * file_bytes + (64 << 20)); m.net = Net(options); }  // c10::Error past it
#pragma once

#include <c10/core/CPUAllocator.h>
#include <c10/util/Exception.h>

#include <cstddef>
#include <mutex>
#include <string>

namespace reenact::training {

class AllocationLimit {
 public:
  explicit AllocationLimit(size_t bytes) {
    install();
    state().limit = bytes, state().used = 0, state().active = true;
  }
  ~AllocationLimit() { state().active = false; }
  AllocationLimit(const AllocationLimit&) = delete;
  AllocationLimit& operator=(const AllocationLimit&) = delete;
  // Puts the counting allocator in place (once; a limit's first use does it too). Call it before
  // a limited load runs beside other threads that allocate tensors, so none sees the swap.
  static void install() {
    static std::once_flag once;
    static Counting counting;
    std::call_once(once, [] {
      counting.base = c10::GetCPUAllocator();
      c10::SetCPUAllocator(&counting, /*priority=*/100);
    });
  }

 private:
  struct State {
    bool active = false;
    size_t limit = 0, used = 0;
  };
  static State& state() {
    thread_local State s;
    return s;
  }
  // Counts this thread's allocations while a limit is active, and hands every allocation to the
  // allocator it replaced (which also frees them: the DataPtr carries that allocator's deleter).
  struct Counting final : c10::Allocator {
    c10::Allocator* base = nullptr;
    c10::DataPtr allocate(size_t n) const override {
      State& s = state();
      if (s.active) {
        s.used += n;
        TORCH_CHECK(s.used <= s.limit, "the model's options ask for more memory (", s.used >> 20,
                    " MB so far) than its file can hold weights for (", s.limit >> 20, " MB)");
      }
      return base->allocate(n);
    }
    c10::DeleterFnPtr raw_deleter() const override { return base->raw_deleter(); }
  };
};

}  // namespace reenact::training
