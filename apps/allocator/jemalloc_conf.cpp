// The programs' allocator settings (jemalloc reads this symbol at start-up; see docs/building.md).
//
// No transparent huge pages for the heap: on this project's 2-core VM the morph spends half a
// second more in the kernel with them (each first touch of a 2 MiB page zeroes all of it, and the
// overlay, the certificate and the glTF buffer touch much of what they get only once), which
// outweighs what the hierarchy's random accesses gain. No background thread: the programs'
// targets are single-threaded. Freed pages are kept (no decay, dirty or muzzy): each stage then
// reuses what the one before freed instead of faulting fresh pages in — 100k <-> 100k morph 4.15 s
// -> 3.8 s, 75k <-> 70k 3.0 s -> 2.7 s, at a higher peak (357 -> 491 MB, 286 -> 325 MB; a
// 30-second decay gains nothing, an immediate one costs 1.7 s). A long-running `serve` so keeps
// the pages of its largest job.
extern "C" {
// NOLINTNEXTLINE: jemalloc looks this global up by name.
const char* malloc_conf = "thp:never,dirty_decay_ms:-1,muzzy_decay_ms:-1";
}
