// Replaces every global allocation function a C++17 program can reach, so a
// test can count heap use by code it calls:
//   - all 8 forms of operator new/new[] and all 12 of operator delete/delete[]
//     (plain, nothrow, sized, aligned and their combinations), and
//   - malloc, calloc, realloc and free, which the program's own definitions
//     interpose for every library in the process.
// Each public call counts once: the replacements go straight to glibc's
// allocator (__libc_malloc and friends) rather than through each other.
// glibc-specific; do not combine with a sanitizer that replaces malloc itself.
#include "counting_allocator.hpp"

#include <atomic>
#include <cstddef>
#include <cstdlib>
#include <new>

extern "C" {
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t count, std::size_t size) noexcept;
void* __libc_realloc(void* pointer, std::size_t size) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;
void __libc_free(void* pointer) noexcept;
}

namespace {

// Constant-initialised, so they work for allocations made during static
// initialisation; lock-free atomics never allocate themselves.
std::atomic<std::size_t> allocations{0};
std::atomic<std::size_t> deallocations{0};

void* allocate(std::size_t size, std::align_val_t alignment) noexcept {
    allocations.fetch_add(1, std::memory_order_relaxed);
    if (size == 0) size = 1;  // operator new must return a unique pointer even for 0 bytes
    const auto align = static_cast<std::size_t>(alignment);
    return align <= __STDCPP_DEFAULT_NEW_ALIGNMENT__ ? __libc_malloc(size) : __libc_memalign(align, size);
}

// The throwing forms; unlike the library's, they do not retry through a new_handler.
void* allocate_or_throw(std::size_t size, std::align_val_t alignment) {
    void* const p = allocate(size, alignment);
    if (p == nullptr) throw std::bad_alloc();
    return p;
}

void deallocate(void* p) noexcept {
    deallocations.fetch_add(1, std::memory_order_relaxed);
    __libc_free(p);  // memory from __libc_memalign is freed the same way
}

constexpr auto kDefault = std::align_val_t{__STDCPP_DEFAULT_NEW_ALIGNMENT__};

}  // namespace

namespace ctrlgen::test {

void reset_heap_calls() noexcept {
    allocations.store(0, std::memory_order_relaxed);
    deallocations.store(0, std::memory_order_relaxed);
}

HeapCalls heap_calls() noexcept {
    return {allocations.load(std::memory_order_relaxed), deallocations.load(std::memory_order_relaxed)};
}

}  // namespace ctrlgen::test

void* operator new(std::size_t n) { return allocate_or_throw(n, kDefault); }
void* operator new[](std::size_t n) { return allocate_or_throw(n, kDefault); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return allocate(n, kDefault); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return allocate(n, kDefault); }
void* operator new(std::size_t n, std::align_val_t a) { return allocate_or_throw(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return allocate_or_throw(n, a); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return allocate(n, a); }
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept { return allocate(n, a); }

void operator delete(void* p) noexcept { deallocate(p); }
void operator delete[](void* p) noexcept { deallocate(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { deallocate(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { deallocate(p); }
void operator delete(void* p, std::size_t) noexcept { deallocate(p); }
void operator delete[](void* p, std::size_t) noexcept { deallocate(p); }
void operator delete(void* p, std::align_val_t) noexcept { deallocate(p); }
void operator delete[](void* p, std::align_val_t) noexcept { deallocate(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { deallocate(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { deallocate(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { deallocate(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { deallocate(p); }

extern "C" {

void* malloc(std::size_t size) noexcept {
    allocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_malloc(size);
}

void* calloc(std::size_t count, std::size_t size) noexcept {
    allocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_calloc(count, size);
}

void* realloc(void* pointer, std::size_t size) noexcept {
    allocations.fetch_add(1, std::memory_order_relaxed);
    return __libc_realloc(pointer, size);
}

void free(void* pointer) noexcept {
    deallocations.fetch_add(1, std::memory_order_relaxed);
    __libc_free(pointer);
}

}  // extern "C"
