//! Upper bounds, in bytes, of what the stages allocate, for the `--max-memory` check that
//! runs before the work starts. Each stage crate exports its own `peak_bytes` built from
//! these; the bounds shared by several stages live here.

/// Bytes of one f64.
pub const F64: u128 = 8;

/// The widest register tile of faer's x86 f64 kernel (AVX-512: 48 rows by 8 columns); the
/// packed operands are rounded up to it.
const TILE_ROWS: u128 = 48;
const TILE_COLS: u128 = 8;
/// The deepest slice of the inner dimension the kernel packs at once.
const DEPTH_BLOCK: u128 = 512;
/// The slab faer's portable fallback kernel (the `gemm` crate) keeps per thread, about the
/// size of an L2 cache: a generous 4 MiB.
const FALLBACK_SLAB: u128 = 4 << 20;

/// Scratch one thread may hold for the product of a `rows x depth` and a `depth x cols`
/// matrix: the packed left operand (rows rounded up to the tile, plus one tile) and the
/// packed right one (likewise), each `min(depth, 512)` deep, as the patched
/// `vendor/private-gemm-x86` sizes them, plus the fallback kernel's slab. The scratch stays
/// allocated for the thread's life and grows to its largest product, so a stage counts its
/// largest product once per thread.
pub fn gemm_scratch_bytes(rows: usize, cols: usize, depth: usize) -> u128 {
    let round = |x: usize, tile: u128| (x as u128).div_ceil(tile) * tile + tile;
    let depth = (depth as u128).min(DEPTH_BLOCK);
    (round(rows, TILE_ROWS) + round(cols, TILE_COLS)) * depth * F64 + FALLBACK_SLAB
}

/// Bytes of an `rows x cols` matrix of f64 (u128: a forged size cannot overflow it).
pub fn matrix_bytes(rows: usize, cols: usize) -> u128 {
    rows as u128 * cols as u128 * F64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_bounds() {
        // 64 rows -> 96 + 48, 149 columns -> 152 + 8, depth 93: (144 + 160) * 93 * 8.
        assert_eq!(gemm_scratch_bytes(64, 149, 93), 304 * 93 * 8 + (4 << 20));
        // The depth is packed 512 at a time.
        assert_eq!(gemm_scratch_bytes(0, 0, 100_000), (48 + 8) * 512 * 8 + (4 << 20));
        assert_eq!(matrix_bytes(usize::MAX, 2), (usize::MAX as u128) * 16);
    }
}
