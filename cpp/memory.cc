// A reserve of address space for unwinding after std::bad_alloc.
//
// OpenVDB's destructors allocate: Tree::clear gathers a tree's nodes into a std::vector before it
// frees them in parallel. When memory runs out inside meshToVolume (or any other OpenVDB call),
// the unwinding after the first std::bad_alloc destroys the partial trees, that allocation
// throws again out of a noexcept destructor, and std::terminate aborts the program instead of
// returning Error::OutOfMemory. So operator new's failure handler keeps a reserve in slices:
// a thread's first failure releases a slice and throws (the work stops); a thread that has
// already thrown is unwinding, and its failures release a slice and retry. The other worker
// threads may eat a slice before they stop, hence several. The reserve is re-armed by the next
// bridge call; it is never written, so it costs address space, not memory.
#include <array>
#include <atomic>
#include <cstdlib>
#include <mutex>
#include <new>

#include "levelset_grid.h"

namespace levelset_grid {
namespace {

// Unwinding clears one tree at a time: its node-pointer vector (8 bytes a node, grown by
// doubling) fits in a slice for trees of up to about a million leaves.
constexpr std::size_t kSliceBytes = std::size_t{16} << 20;
std::array<std::atomic<void *>, 4> slices{};

// Bumped whenever the reserve is re-armed, so that "this thread has thrown" means: since then.
std::atomic<unsigned> episode{1};
thread_local unsigned thrown_in = 0;

std::new_handler previous_handler = nullptr;

bool release_slice() {
    for (auto &s : slices) {
        if (void *r = s.exchange(nullptr)) {
            std::free(r);
            return true;
        }
    }
    return false;
}

// operator new calls this when an allocation fails, and retries if it returns.
void on_allocation_failure() {
    const unsigned now = episode.load(std::memory_order_acquire);
    const bool unwinding = thrown_in == now;
    if (release_slice()) {
        if (unwinding) {
            return;
        }
        thrown_in = now;
        throw std::bad_alloc();
    }
    if (previous_handler != nullptr) {
        previous_handler();  // the program's own handler: frees memory and returns, or throws
        return;
    }
    thrown_in = now;
    throw std::bad_alloc();
}

}  // namespace

void arm_memory_reserve() noexcept {
    static std::once_flag installed;
    try {
        std::call_once(installed,
                       [] { previous_handler = std::set_new_handler(on_allocation_failure); });
    } catch (...) {
        return;  // no handler: bad_alloc is still caught, only the unwinding has no reserve
    }
    bool rearmed = false;
    for (auto &s : slices) {
        if (s.load(std::memory_order_acquire) != nullptr) {
            continue;
        }
        void *r = std::malloc(kSliceBytes);
        void *expected = nullptr;
        if (r != nullptr && !s.compare_exchange_strong(expected, r)) {
            std::free(r);  // another thread armed it first
        }
        rearmed = true;
    }
    if (rearmed) {
        episode.fetch_add(1, std::memory_order_acq_rel);
    }
}

}  // namespace levelset_grid
