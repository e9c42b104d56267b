#pragma once
/// An allocator for big arrays read and written at random (accumulators, radiance maps): blocks
/// of 2 MiB and more are 2 MiB-aligned and marked for transparent huge pages (madvise), so that
/// their random accesses stop missing the TLB (a 22 MB array spans 5 600 pages of 4 KiB, far more
/// than the TLB holds). Where the kernel gives no huge pages it is an aligned allocation and no more.
#include <cstddef>
#include <cstdlib>
#include <new>

#include <sys/mman.h>

namespace delight {

template <class T> struct HugePageAllocator {
    using value_type = T;
    static constexpr std::size_t kHuge = std::size_t(2) << 20;
    HugePageAllocator() = default;
    template <class U> constexpr HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
    T* allocate(std::size_t n) {
        const std::size_t bytes = n * sizeof(T);
        if (bytes < kHuge) {
            if (void* p = ::operator new(bytes, std::align_val_t(alignof(T) > 64 ? alignof(T) : 64))) return static_cast<T*>(p);
            throw std::bad_alloc();
        }
        const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
        void* p = std::aligned_alloc(kHuge, rounded);
        if (!p) throw std::bad_alloc();
        ::madvise(p, rounded, MADV_HUGEPAGE);  // advice only: a failure leaves 4 KiB pages
        return static_cast<T*>(p);
    }
    void deallocate(T* p, std::size_t n) noexcept {
        if (n * sizeof(T) < kHuge) ::operator delete(p, std::align_val_t(alignof(T) > 64 ? alignof(T) : 64));
        else std::free(p);
    }
    template <class U> bool operator==(const HugePageAllocator<U>&) const noexcept { return true; }
};

}  // namespace delight
