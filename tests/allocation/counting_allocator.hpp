// Counts of calls into the heap, made by the replacements of the global
// allocation functions in counting_allocator.cpp (every operator new/delete
// form, malloc, calloc, realloc and free). Linking that file into a test
// binary replaces them for the whole process.
#pragma once

#include <cstddef>

namespace ctrlgen::test {

struct HeapCalls {
    std::size_t allocations;    // operator new (every form), malloc, calloc, realloc
    std::size_t deallocations;  // operator delete (every form), free
};

// Sets both counts to zero.
void reset_heap_calls() noexcept;

// The counts since the last reset.
HeapCalls heap_calls() noexcept;

}  // namespace ctrlgen::test
