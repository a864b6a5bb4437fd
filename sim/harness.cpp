// The verilated pipeline on a stimulus file: feeds its triangle records,
// collects its pixel records, writes them with the cycle of each transfer.
//
//   harness STIMULUS RESPONSE READY SEED EXPECT MAX_CYCLES
//
// READY is the probability that o.ready is high in a cycle (1: always);
// the run stops after EXPECT pixels or MAX_CYCLES cycles. Cycle c is the
// c-th rising clock edge after reset; a transfer "in cycle c" is one where
// valid and ready were both high just before that edge, as in
// arcshade.sim.pysim. File formats: arcshade/sim/stream_files.py.
//
// Built by arcshade.sim.verilator with IN_BITS and OUT_BITS defined: the
// widths of the input and output payloads.

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "Varcshade_pipeline.h"
#include "verilated.h"

#if !defined(IN_BITS) || !defined(OUT_BITS)
#error "IN_BITS and OUT_BITS must be defined"
#endif
#define IN_BYTES ((IN_BITS + 7) / 8)
#define OUT_BYTES ((OUT_BITS + 7) / 8)

namespace {

// Header of both files: magic, kind, payload bits, record count, cycles.
struct Header {
    char magic[4];
    uint32_t kind;
    uint32_t bits;
    uint32_t count;
    uint64_t cycles;
};
static_assert(sizeof(Header) == 24, "the header is 24 bytes");

constexpr uint32_t STIMULUS = 1, RESPONSE = 2;

// Ports of up to 64 bits are plain integers, wider ones VlWide arrays of
// 32-bit words, least significant first: either way the little-endian bytes
// of the record, copied in.
template <std::size_t N> void put(VlWide<N>& port, const uint8_t* bytes) {
    std::memset(port.data(), 0, N * sizeof(EData));
    std::memcpy(port.data(), bytes, IN_BYTES);
}
template <typename T> void put(T& port, const uint8_t* bytes) {
    uint64_t v = 0;
    std::memcpy(&v, bytes, IN_BYTES);
    port = static_cast<T>(v);
}
template <std::size_t N> void get(const VlWide<N>& port, uint8_t* bytes) {
    std::memcpy(bytes, port.data(), OUT_BYTES);
}
template <typename T> void get(const T& port, uint8_t* bytes) {
    uint64_t v = port;
    std::memcpy(bytes, &v, OUT_BYTES);
}

[[noreturn]] void fail(const char* what, const char* path) {
    std::fprintf(stderr, "harness: %s: %s\n", path, what);
    std::exit(2);
}

// splitmix64: a small, well-mixed generator for the backpressure pattern
uint64_t next(uint64_t& s) {
    uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 7) {
        std::fprintf(stderr, "usage: harness STIMULUS RESPONSE READY SEED EXPECT MAX_CYCLES\n");
        return 2;
    }
    const char* stim_path = argv[1];
    const char* resp_path = argv[2];
    const double ready = std::atof(argv[3]);
    uint64_t seed = std::strtoull(argv[4], nullptr, 10);
    const uint64_t expect = std::strtoull(argv[5], nullptr, 10);
    const uint64_t max_cycles = std::strtoull(argv[6], nullptr, 10);

    FILE* f = std::fopen(stim_path, "rb");
    if (!f) fail("cannot open", stim_path);
    Header h;
    if (std::fread(&h, sizeof h, 1, f) != 1 || std::memcmp(h.magic, "ARCS", 4) != 0 ||
        h.kind != STIMULUS)
        fail("not a stimulus file", stim_path);
    if (h.bits != IN_BITS) fail("record width does not match this build", stim_path);
    std::vector<uint8_t> records(static_cast<std::size_t>(h.count) * IN_BYTES);
    if (h.count && std::fread(records.data(), IN_BYTES, h.count, f) != h.count)
        fail("truncated", stim_path);
    std::fclose(f);

    auto context = std::make_unique<VerilatedContext>();
    auto top = std::make_unique<Varcshade_pipeline>(context.get());

    // one reset cycle: every register takes its initial value
    top->clk = 0;
    top->rst = 1;
    top->i___05Fvalid = 0;
    top->o___05Fready = 0;
    top->eval();
    top->clk = 1;
    top->eval();
    top->rst = 0;

    const uint64_t threshold = static_cast<uint64_t>(ready * 18446744073709551615.0);
    std::vector<uint32_t> out_cycles;
    std::vector<uint8_t> out_records;
    out_cycles.reserve(expect);
    out_records.reserve(expect * OUT_BYTES);
    uint64_t k = 0, c = 0;
    for (; c < max_cycles && out_cycles.size() < expect; ++c) {
        const bool have = k < h.count;
        top->i___05Fvalid = have;
        if (have) put(top->i___05Fpayload, &records[k * IN_BYTES]);
        const bool r = ready >= 1.0 || next(seed) < threshold;
        top->o___05Fready = r;
        top->clk = 0;
        top->eval();
        const bool took = have && top->i___05Fready;
        if (r && top->o___05Fvalid) {
            out_cycles.push_back(static_cast<uint32_t>(c));
            out_records.resize(out_records.size() + OUT_BYTES);
            get(top->o___05Fpayload, &out_records[out_records.size() - OUT_BYTES]);
        }
        top->clk = 1;
        top->eval();
        if (took) ++k;
    }
    top->final();

    FILE* o = std::fopen(resp_path, "wb");
    if (!o) fail("cannot create", resp_path);
    Header r{{'A', 'R', 'C', 'S'}, RESPONSE, OUT_BITS, static_cast<uint32_t>(out_cycles.size()),
             c};
    bool ok = std::fwrite(&r, sizeof r, 1, o) == 1;
    if (r.count) {
        ok = ok && std::fwrite(out_cycles.data(), sizeof(uint32_t), r.count, o) == r.count;
        ok = ok && std::fwrite(out_records.data(), OUT_BYTES, r.count, o) == r.count;
    }
    if (std::fclose(o) != 0 || !ok) fail("write failed", resp_path);
    return 0;
}
