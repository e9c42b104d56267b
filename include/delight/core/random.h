#pragma once
/// Reproducible random numbers: PCG32 streams keyed by work item (never by thread).
#include <cstdint>

namespace delight {

/// PCG32 (O'Neill 2014): small state, good statistics, independent streams.
class Pcg32 {
public:
    /// Stream `seq` of generator `seed` (e.g. seed = user seed, seq = pixel or texel index).
    explicit Pcg32(uint64_t seed = 0x853c49e6748fea9bULL, uint64_t seq = 0xda3e39cb94b95bdbULL) { seed_with(seed, seq); }
    void seed_with(uint64_t seed, uint64_t seq) {
        m_state = 0u;
        m_inc = (seq << 1u) | 1u;
        next_u32();
        m_state += seed;
        next_u32();
    }
    uint32_t next_u32() {
        uint64_t old = m_state;
        m_state = old * 6364136223846793005ULL + m_inc;
        uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((-rot) & 31));
    }
    /// Uniform float in [0, 1).
    float next_float() { return float(next_u32() >> 8) * 0x1p-24f; }
    /// Uniform double in [0, 1).
    double next_double() { return double((uint64_t(next_u32()) << 21) ^ (next_u32() >> 11)) * 0x1p-53; }

private:
    uint64_t m_state = 0, m_inc = 0;
};

/// 64-bit mix (splitmix64 finaliser) to derive stream ids from several keys.
constexpr uint64_t mix64(uint64_t x) {
    x ^= x >> 30; x *= 0xbf58476d1ce4e5b9ULL;
    x ^= x >> 27; x *= 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

}  // namespace delight
