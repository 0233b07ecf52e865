// The programs' allocator settings (jemalloc reads this symbol at start-up; see docs/building.md).
//
// No transparent huge pages for the heap: on this project's 2-core VM the morph spends half a
// second more in the kernel with them (each first touch of a 2 MiB page zeroes all of it, and the
// overlay, the certificate and the glTF buffer touch much of what they get only once), which
// outweighs what the hierarchy's random accesses gain. No background thread: the programs'
// targets are single-threaded.
extern "C" {
// NOLINTNEXTLINE: jemalloc looks this global up by name.
const char* malloc_conf = "thp:never";
}
