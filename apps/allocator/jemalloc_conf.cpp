// The programs' allocator settings (jemalloc reads this symbol at start-up; see docs/building.md).
//
// Transparent huge pages for the heap: the hierarchies, overlays and triangulations fill hundreds
// of megabytes that are touched once at random, and on a VM every 4 KiB first touch is a costly
// page fault (10 % of MAPS on bunny00). The machine's THP mode is usually "madvise", so the
// allocator must ask for them. No background thread: the programs' targets are single-threaded.
extern "C" {
// NOLINTNEXTLINE: jemalloc looks this global up by name.
const char* malloc_conf = "thp:always,metadata_thp:auto";
}
