//! A baseline JPEG encoder for flat-shaded frames that writes, byte for byte, what libjpeg-turbo 3 writes for the
//! same RGB8 image at the same quality with 4:2:0 chroma, its default (accurate integer) DCT and the standard
//! Huffman tables.
//!
//! Why praxis has its own encoder: the house world draws flat-coloured faces, and about 80 % of the 16x16 blocks of its
//! frames hold one colour. libjpeg-turbo converts, downsamples and transforms every block all the same; here a
//! block of one colour is converted once and written as its DC term alone, which is exactly what the full
//! arithmetic would give (a constant block's DCT has no AC terms). Every other step is libjpeg-turbo's integer
//! arithmetic (jccolor.c, jcsample.c, jfdctint.c, jcdctmgr.c, jchuff.c), edges included, so the bytes are the
//! same; a test holds the two side by side on many frames and sizes.

/// The tables for one quality: quantisation (natural order) and its divisors, and the Huffman codes; index 0 is
/// luma, 1 chroma.
struct Tables {
    quant: [[u16; 64]; 2],
    divisors: [Divisors; 2],
    dc: [Huffman<12>; 2],
    ac: [Huffman<256>; 2],
}

/// libjpeg-turbo's division by reciprocal for one table, as its SIMD quantiser computes it in 16-bit lanes:
/// `q = mulhi(mulhi(|x| + corr, recip), scale)`, with the sign put back. (`scale` is `2^(32 - shift)`, so this is
/// `((|x| + corr) * recip) >> shift`, the C quantiser's form.) One array per term, so the loop vectorises.
struct Divisors {
    recip: [u16; 64],
    corr: [u16; 64],
    scale: [u16; 64],
}

impl Divisors {
    /// libjpeg-turbo's `compute_reciprocal` (16-bit DCT elements, as in its SIMD builds) of each of 8 q: the
    /// accurate DCT's output is 8 times the true coefficients. The divisors are at least 8, so the shift is 18 or
    /// more and `scale` fits in 16 bits.
    fn new(quant: &[u16; 64]) -> Self {
        let mut d = Self { recip: [0; 64], corr: [0; 64], scale: [0; 64] };
        for (i, &q) in quant.iter().enumerate() {
            let divisor = u32::from(q) << 3;
            let b = 31 - divisor.leading_zeros();
            let mut r = 16 + b;
            let mut fq = (1u32 << r) / divisor;
            let fr = (1u32 << r) % divisor;
            let mut c = divisor / 2;
            if fr == 0 {
                fq >>= 1;
                r -= 1;
            } else if fr <= divisor / 2 {
                c += 1;
            } else {
                fq += 1;
            }
            (d.recip[i], d.corr[i], d.scale[i]) = (fq as u16, c as u16, (1u32 << (32 - r)) as u16);
        }
        d
    }

    /// Quantises a transformed block.
    fn quantise(&self, coef: &[i16; 64]) -> [i16; 64] {
        let mut out = [0i16; 64];
        for i in 0..64 {
            out[i] = quantise_one(coef[i], self.recip[i], self.corr[i], self.scale[i]);
        }
        out
    }

    /// The DC term alone.
    fn quantise_dc(&self, dc: i16) -> i16 {
        quantise_one(dc, self.recip[0], self.corr[0], self.scale[0])
    }
}

/// One coefficient, by the reciprocal form above.
#[inline(always)]
fn quantise_one(x: i16, recip: u16, corr: u16, scale: u16) -> i16 {
    let t = x.unsigned_abs().wrapping_add(corr);
    let t = ((u32::from(t) * u32::from(recip)) >> 16) as u16;
    let q = ((u32::from(t) * u32::from(scale)) >> 16) as i16;
    if x < 0 { -q } else { q }
}

/// A Huffman code per symbol: (code, length).
struct Huffman<const N: usize> {
    codes: [(u32, u32); N],
}

impl<const N: usize> Huffman<N> {
    /// Canonical codes from the counts per length and the symbols (jpeg_make_c_derived_tbl).
    fn new(counts: &[u8; 16], symbols: &[u8]) -> Self {
        let mut codes = [(0, 0); N];
        let (mut code, mut next) = (0u32, 0);
        for (len, &n) in (1..=16).zip(counts) {
            for &s in &symbols[next..next + usize::from(n)] {
                codes[usize::from(s)] = (code, len);
                code += 1;
            }
            next += usize::from(n);
            code <<= 1;
        }
        Self { codes }
    }
}

/// The row-major index of each zigzag position (libjpeg's `jpeg_natural_order`).
const NATURAL_ORDER: [usize; 64] = [
    0, 1, 8, 16, 9, 2, 3, 10, 17, 24, 32, 25, 18, 11, 4, 5, 12, 19, 26, 33, 40, 48, 41, 34, 27, 20, 13, 6, 7, 14, 21,
    28, 35, 42, 49, 56, 57, 50, 43, 36, 29, 22, 15, 23, 30, 37, 44, 51, 58, 59, 52, 45, 38, 31, 39, 46, 53, 60, 61, 54,
    47, 55, 62, 63,
];

/// The JPEG standard's example tables (K.1, K.2), natural order.
const LUMA_QUANT: [u16; 64] = [
    16, 11, 10, 16, 24, 40, 51, 61, 12, 12, 14, 19, 26, 58, 60, 55, 14, 13, 16, 24, 40, 57, 69, 56, 14, 17, 22, 29, 51,
    87, 80, 62, 18, 22, 37, 56, 68, 109, 103, 77, 24, 35, 55, 64, 81, 104, 113, 92, 49, 64, 78, 87, 103, 121, 120, 101,
    72, 92, 95, 98, 112, 100, 103, 99,
];
const CHROMA_QUANT: [u16; 64] = [
    17, 18, 24, 47, 99, 99, 99, 99, 18, 21, 26, 66, 99, 99, 99, 99, 24, 26, 56, 99, 99, 99, 99, 99, 47, 66, 99, 99, 99,
    99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99, 99,
    99, 99, 99, 99, 99, 99,
];

/// The standard's typical Huffman tables (K.3): counts per code length, then symbols.
const DC_LUMA_COUNTS: [u8; 16] = [0, 1, 5, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0];
const DC_CHROMA_COUNTS: [u8; 16] = [0, 3, 1, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0];
const DC_SYMBOLS: [u8; 12] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11];
const AC_LUMA_COUNTS: [u8; 16] = [0, 2, 1, 3, 3, 2, 4, 3, 5, 5, 4, 4, 0, 0, 1, 0x7d];
const AC_LUMA_SYMBOLS: [u8; 162] = [
    0x01, 0x02, 0x03, 0x00, 0x04, 0x11, 0x05, 0x12, 0x21, 0x31, 0x41, 0x06, 0x13, 0x51, 0x61, 0x07, 0x22, 0x71, 0x14,
    0x32, 0x81, 0x91, 0xa1, 0x08, 0x23, 0x42, 0xb1, 0xc1, 0x15, 0x52, 0xd1, 0xf0, 0x24, 0x33, 0x62, 0x72, 0x82, 0x09,
    0x0a, 0x16, 0x17, 0x18, 0x19, 0x1a, 0x25, 0x26, 0x27, 0x28, 0x29, 0x2a, 0x34, 0x35, 0x36, 0x37, 0x38, 0x39, 0x3a,
    0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63, 0x64, 0x65,
    0x66, 0x67, 0x68, 0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a, 0x83, 0x84, 0x85, 0x86, 0x87, 0x88,
    0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7, 0xa8, 0xa9,
    0xaa, 0xb2, 0xb3, 0xb4, 0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8, 0xc9, 0xca,
    0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe1, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7, 0xe8, 0xe9, 0xea,
    0xf1, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8, 0xf9, 0xfa,
];
const AC_CHROMA_COUNTS: [u8; 16] = [0, 2, 1, 2, 4, 4, 3, 4, 7, 5, 4, 4, 0, 1, 2, 0x77];
const AC_CHROMA_SYMBOLS: [u8; 162] = [
    0x00, 0x01, 0x02, 0x03, 0x11, 0x04, 0x05, 0x21, 0x31, 0x06, 0x12, 0x41, 0x51, 0x07, 0x61, 0x71, 0x13, 0x22, 0x32,
    0x81, 0x08, 0x14, 0x42, 0x91, 0xa1, 0xb1, 0xc1, 0x09, 0x23, 0x33, 0x52, 0xf0, 0x15, 0x62, 0x72, 0xd1, 0x0a, 0x16,
    0x24, 0x34, 0xe1, 0x25, 0xf1, 0x17, 0x18, 0x19, 0x1a, 0x26, 0x27, 0x28, 0x29, 0x2a, 0x35, 0x36, 0x37, 0x38, 0x39,
    0x3a, 0x43, 0x44, 0x45, 0x46, 0x47, 0x48, 0x49, 0x4a, 0x53, 0x54, 0x55, 0x56, 0x57, 0x58, 0x59, 0x5a, 0x63, 0x64,
    0x65, 0x66, 0x67, 0x68, 0x69, 0x6a, 0x73, 0x74, 0x75, 0x76, 0x77, 0x78, 0x79, 0x7a, 0x82, 0x83, 0x84, 0x85, 0x86,
    0x87, 0x88, 0x89, 0x8a, 0x92, 0x93, 0x94, 0x95, 0x96, 0x97, 0x98, 0x99, 0x9a, 0xa2, 0xa3, 0xa4, 0xa5, 0xa6, 0xa7,
    0xa8, 0xa9, 0xaa, 0xb2, 0xb3, 0xb4, 0xb5, 0xb6, 0xb7, 0xb8, 0xb9, 0xba, 0xc2, 0xc3, 0xc4, 0xc5, 0xc6, 0xc7, 0xc8,
    0xc9, 0xca, 0xd2, 0xd3, 0xd4, 0xd5, 0xd6, 0xd7, 0xd8, 0xd9, 0xda, 0xe2, 0xe3, 0xe4, 0xe5, 0xe6, 0xe7, 0xe8, 0xe9,
    0xea, 0xf2, 0xf3, 0xf4, 0xf5, 0xf6, 0xf7, 0xf8, 0xf9, 0xfa,
];

impl Tables {
    fn new(quality: u8) -> Self {
        // jpeg_quality_scaling, then jpeg_add_quant_table with force_baseline.
        let q = u32::from(quality.clamp(1, 100));
        let scale = if q < 50 { 5000 / q } else { 200 - q * 2 };
        let scaled = |basic: &[u16; 64]| basic.map(|b| ((u32::from(b) * scale + 50) / 100).clamp(1, 255) as u16);
        let quant = [scaled(&LUMA_QUANT), scaled(&CHROMA_QUANT)];
        // The accurate integer DCT's output is 8 times the true coefficients: libjpeg divides by 8q.
        let divisors = [Divisors::new(&quant[0]), Divisors::new(&quant[1])];
        Self {
            quant,
            divisors,
            dc: [Huffman::new(&DC_LUMA_COUNTS, &DC_SYMBOLS), Huffman::new(&DC_CHROMA_COUNTS, &DC_SYMBOLS)],
            ac: [Huffman::new(&AC_LUMA_COUNTS, &AC_LUMA_SYMBOLS), Huffman::new(&AC_CHROMA_COUNTS, &AC_CHROMA_SYMBOLS)],
        }
    }
}

/// Entropy-coded bits, with a 0x00 stuffed after every 0xFF byte. Bits gather in a 64-bit word and leave 32
/// at a time, as four bytes at once unless one of them is 0xFF, into a staging array that goes to `out` after
/// each MCU: with no call on the way (a `Vec` push may grow), the word and count stay in registers.
struct BitWriter<'a> {
    out: &'a mut Vec<u8>,
    stage: [u8; STAGE_BYTES],
    staged: usize,
    acc: u64,
    bits: u32,
}

/// Room for one MCU's worst case (six blocks of 64 codes of at most 27 bits, every byte stuffed: 2,592 bytes)
/// and the final flush's at most 8, on top of what may stay staged.
const STAGE_BYTES: usize = 8192;
const MCU_WORST_BYTES: usize = 2600;

impl BitWriter<'_> {
    fn new(out: &mut Vec<u8>) -> BitWriter<'_> {
        BitWriter { out, stage: [0; STAGE_BYTES], staged: 0, acc: 0, bits: 0 }
    }

    /// Appends the low `len` bits of `value` (`len` at most 27: a code and its value bits together).
    #[inline(always)]
    fn put(&mut self, value: u32, len: u32) {
        self.acc = (self.acc << len) | u64::from(value & ((1u64 << len) - 1) as u32);
        self.bits += len;
        if self.bits >= 32 {
            self.bits -= 32;
            let word = (self.acc >> self.bits) as u32;
            // A zero byte in !word is a 0xFF byte in word.
            let inverted = !word;
            if (inverted.wrapping_sub(0x0101_0101) & !inverted & 0x8080_8080) == 0 {
                self.stage[self.staged..self.staged + 4].copy_from_slice(&word.to_be_bytes());
                self.staged += 4;
            } else {
                for byte in word.to_be_bytes() {
                    self.push(byte);
                }
            }
        }
    }

    fn push(&mut self, byte: u8) {
        self.stage[self.staged] = byte;
        self.staged += 1;
        if byte == 0xFF {
            self.stage[self.staged] = 0;
            self.staged += 1;
        }
    }

    /// Moves the staged bytes to `out` when another MCU might not fit.
    fn end_mcu(&mut self) {
        if self.staged > STAGE_BYTES - MCU_WORST_BYTES {
            self.out.extend_from_slice(&self.stage[..self.staged]);
            self.staged = 0;
        }
    }

    /// Writes the bits left, the last byte padded with ones, as libjpeg does.
    fn flush(&mut self) {
        let pad = (8 - self.bits % 8) % 8;
        self.acc = (self.acc << pad) | ((1 << pad) - 1);
        self.bits += pad;
        while self.bits >= 8 {
            self.bits -= 8;
            self.push((self.acc >> self.bits) as u8);
        }
        self.out.extend_from_slice(&self.stage[..self.staged]);
        self.staged = 0;
    }
}

/// Bits needed for `v`'s magnitude.
fn bit_len(v: u32) -> u32 {
    32 - v.leading_zeros()
}

/// Writes one block's quantised coefficients (natural order), DC as a difference from the component's last.
/// Zero terms are skipped by a bit mask of the others, in zigzag order: most terms of most blocks are zero.
fn put_block(bits: &mut BitWriter, coef: &[i16; 64], last_dc: &mut i32, dc: &Huffman<12>, ac: &Huffman<256>) {
    put_dc(bits, i32::from(coef[0]), last_dc, dc);
    let zigzag: [i16; 64] = NATURAL_ORDER.map(|k| coef[k]);
    let mut nonzero = zigzag.iter().enumerate().fold(0u64, |m, (i, &v)| m | (u64::from(v != 0) << i)) & !1;
    let mut last = 0;
    while nonzero != 0 {
        let k = nonzero.trailing_zeros();
        nonzero &= nonzero - 1;
        let mut run = k - last - 1;
        last = k;
        while run > 15 {
            let (code, len) = ac.codes[0xF0];
            bits.put(code, len);
            run -= 16;
        }
        let v = i32::from(zigzag[k as usize]);
        let n = bit_len(v.unsigned_abs());
        let (code, len) = ac.codes[((run << 4) + n) as usize];
        bits.put(code, len);
        bits.put(if v < 0 { (v - 1) as u32 } else { v as u32 }, n);
    }
    if last < 63 {
        let (code, len) = ac.codes[0];
        bits.put(code, len);
    }
}

/// A block with no AC terms: its DC, then end-of-block.
fn put_dc_block(bits: &mut BitWriter, dc_value: i32, last_dc: &mut i32, dc: &Huffman<12>, ac: &Huffman<256>) {
    put_dc(bits, dc_value, last_dc, dc);
    let (code, len) = ac.codes[0];
    bits.put(code, len);
}

fn put_dc(bits: &mut BitWriter, value: i32, last_dc: &mut i32, dc: &Huffman<12>) {
    let diff = value - *last_dc;
    *last_dc = value;
    let n = bit_len(diff.unsigned_abs());
    let (code, len) = dc.codes[n as usize];
    bits.put(code, len);
    if n > 0 {
        bits.put(if diff < 0 { (diff - 1) as u32 } else { diff as u32 }, n);
    }
}

/// libjpeg's RGB to YCbCr (jccolor.c): 16-bit fixed point, rounded.
#[inline(always)]
fn ycc(p: [u8; 3]) -> [i32; 3] {
    let [r, g, b] = p.map(i32::from);
    const HALF: i32 = 1 << 15;
    const CBCR_OFFSET: i32 = 128 << 16;
    [
        (19595 * r + 38470 * g + 7471 * b + HALF) >> 16,
        (-11059 * r - 21709 * g + 32768 * b + CBCR_OFFSET + HALF - 1) >> 16,
        (32768 * r - 27439 * g - 5329 * b + CBCR_OFFSET + HALF - 1) >> 16,
    ]
}

/// Eight values, one per row (or column) being transformed: every 1-D step below is the same operation across
/// the lanes, which LLVM turns into vector code.
type Lanes = [i32; 8];

fn lanes(f: impl Fn(usize) -> i32) -> Lanes {
    std::array::from_fn(f)
}

/// One pass of the accurate integer forward DCT (jfdctint.c) over eight rows or columns at once: `v[k]` holds
/// element `k` of each, and the result's `[k]` holds coefficient `k` of each.
fn fdct_pass(v: &[Lanes; 8], first: bool) -> [Lanes; 8] {
    const CONST_BITS: i32 = 13;
    const PASS1_BITS: i32 = 2;
    const F_0_298: i32 = 2446;
    const F_0_390: i32 = 3196;
    const F_0_541: i32 = 4433;
    const F_0_765: i32 = 6270;
    const F_0_899: i32 = 7373;
    const F_1_175: i32 = 9633;
    const F_1_501: i32 = 12299;
    const F_1_847: i32 = 15137;
    const F_1_961: i32 = 16069;
    const F_2_053: i32 = 16819;
    const F_2_562: i32 = 20995;
    const F_3_072: i32 = 25172;
    let shift = if first { CONST_BITS - PASS1_BITS } else { CONST_BITS + PASS1_BITS };
    let descale = |x: i32, n: i32| (x + (1 << (n - 1))) >> n;
    let mut out = [[0; 8]; 8];
    for l in 0..8 {
        let (tmp0, tmp7) = (v[0][l] + v[7][l], v[0][l] - v[7][l]);
        let (tmp1, tmp6) = (v[1][l] + v[6][l], v[1][l] - v[6][l]);
        let (tmp2, tmp5) = (v[2][l] + v[5][l], v[2][l] - v[5][l]);
        let (tmp3, tmp4) = (v[3][l] + v[4][l], v[3][l] - v[4][l]);
        let (tmp10, tmp13) = (tmp0 + tmp3, tmp0 - tmp3);
        let (tmp11, tmp12) = (tmp1 + tmp2, tmp1 - tmp2);
        if first {
            out[0][l] = (tmp10 + tmp11) << PASS1_BITS;
            out[4][l] = (tmp10 - tmp11) << PASS1_BITS;
        } else {
            out[0][l] = descale(tmp10 + tmp11, PASS1_BITS);
            out[4][l] = descale(tmp10 - tmp11, PASS1_BITS);
        }
        let z1 = (tmp12 + tmp13) * F_0_541;
        out[2][l] = descale(z1 + tmp13 * F_0_765, shift);
        out[6][l] = descale(z1 - tmp12 * F_1_847, shift);
        let (z1, z2, z3, z4) = (tmp4 + tmp7, tmp5 + tmp6, tmp4 + tmp6, tmp5 + tmp7);
        let z5 = (z3 + z4) * F_1_175;
        let (tmp4, tmp5, tmp6, tmp7) = (tmp4 * F_0_298, tmp5 * F_2_053, tmp6 * F_3_072, tmp7 * F_1_501);
        let (z1, z2) = (-z1 * F_0_899, -z2 * F_2_562);
        let (z3, z4) = (-z3 * F_1_961 + z5, -z4 * F_0_390 + z5);
        out[7][l] = descale(tmp4 + z1 + z3, shift);
        out[5][l] = descale(tmp5 + z2 + z4, shift);
        out[3][l] = descale(tmp6 + z2 + z3, shift);
        out[1][l] = descale(tmp7 + z1 + z4, shift);
    }
    out
}

/// Level-shifts, transforms (8 times the true coefficients, as jfdctint.c) and quantises one block of samples.
fn transform(samples: &[i32; 64], divisors: &Divisors) -> [i16; 64] {
    // Rows first, eight at once: lane i is row i, so `columns[j]` holds column j.
    let columns: [Lanes; 8] = std::array::from_fn(|j| lanes(|i| samples[i * 8 + j] - 128));
    let rows = fdct_pass(&columns, true); // rows[u][i]: coefficient u of row i
    // Then columns: lane u is column u.
    let by_row: [Lanes; 8] = std::array::from_fn(|i| lanes(|u| rows[u][i]));
    let coef = fdct_pass(&by_row, false); // coef[v][u]: coefficient (v, u)
    // The coefficients fit 16 bits (libjpeg-turbo keeps them in 16-bit lanes too).
    divisors.quantise(&std::array::from_fn(|k| coef[k / 8][k % 8] as i16))
}

/// A constant block's quantised DC: its DCT is 64 (s - 128) with no AC terms.
fn flat_dc(sample: i32, divisors: &Divisors) -> i32 {
    i32::from(divisors.quantise_dc((64 * (sample - 128)) as i16))
}

/// The samples of one 16x16 MCU: four 8x8 luma blocks (left to right, top to bottom) and the two 8x8 chroma blocks.
struct Mcu {
    luma: [[i32; 64]; 4],
    cb: [i32; 64],
    cr: [i32; 64],
}

/// A 16-pixel row of one colour, as six words: the colour's bytes repeat every 24 bytes, so three words repeat.
fn flat_row(colour: [u8; 3]) -> [u64; 6] {
    let mut bytes = [0u8; 24];
    for px in bytes.chunks_exact_mut(3) {
        px.copy_from_slice(&colour);
    }
    let word = |i: usize| u64::from_ne_bytes(std::array::from_fn(|k| bytes[i * 8 + k]));
    let [a, b, c] = [word(0), word(1), word(2)];
    [a, b, c, a, b, c]
}

/// Whether a 16-pixel row (48 bytes) equals `want`: compared as words, branch-free (a slice or array compare here
/// is a call to `memcmp`, which costs more than the compare).
fn row_is(row: &[u8], want: &[u64; 6]) -> bool {
    let word = |i: usize| u64::from_ne_bytes(std::array::from_fn(|k| row[i * 8 + k]));
    (0..6).fold(0, |diff, i| diff | (word(i) ^ want[i])) == 0
}

/// The image being encoded.
struct Image<'a> {
    rgb: &'a [u8],
    width: usize,
    height: usize,
}

impl Image<'_> {
    fn pixel(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y.min(self.height - 1) * self.width + x.min(self.width - 1)) * 3;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// The colour of MCU (mx, my) when all its 256 pixels are inside the image and share it.
    fn flat_mcu(&self, mx: usize, my: usize) -> Option<[u8; 3]> {
        let (x0, y0) = (mx * 16, my * 16);
        if x0 + 16 > self.width || y0 + 16 > self.height {
            return None;
        }
        let stride = self.width * 3;
        let at = y0 * stride + x0 * 3;
        let colour = [self.rgb[at], self.rgb[at + 1], self.rgb[at + 2]];
        let want = flat_row(colour);
        // Row by row, so a block with an edge stops at the first row that shows it.
        (0..16).all(|r| row_is(&self.rgb[at + r * stride..][..48], &want)).then_some(colour)
    }

    /// The MCU's samples, padded past the image's right and bottom edges as libjpeg pads them: full-resolution
    /// columns repeat the last column; luma rows repeat the last row; chroma rows are downsampled from rows padded
    /// to an even count, and chroma rows past that repeat the last chroma row.
    fn mcu(&self, mx: usize, my: usize, out: &mut Mcu) {
        let (x0, y0) = (mx * 16, my * 16);
        // Cb and Cr at full resolution, to be downsampled.
        let (mut cb_full, mut cr_full) = ([[0i32; 16]; 16], [[0i32; 16]; 16]);
        let chroma_rows = self.height.div_ceil(2);
        let inside = x0 + 16 <= self.width && y0 + 16 <= self.height;
        let stride = self.width * 3;
        // One byte past the 16 pixels, so every pixel reads as a 4-byte word.
        let mut padded = [0u8; 49];
        for (r, (cb_row, cr_row)) in cb_full.iter_mut().zip(cr_full.iter_mut()).enumerate() {
            let at = (y0 + r) * stride + x0 * 3;
            let row: &[u8] = if inside && at + 49 <= self.rgb.len() {
                &self.rgb[at..at + 49]
            } else {
                for (c, px) in padded.chunks_exact_mut(3).enumerate() {
                    px.copy_from_slice(&self.pixel(x0 + c, y0 + r));
                }
                &padded
            };
            let word = |c: usize| u32::from_le_bytes([row[3 * c], row[3 * c + 1], row[3 * c + 2], row[3 * c + 3]]);
            let (mut last, mut ycc_last) = (u32::MAX, [0i32; 3]);
            for (half, luma) in out.luma[(r / 8) * 2..(r / 8) * 2 + 2].iter_mut().enumerate() {
                for c in half * 8..half * 8 + 8 {
                    // Faces are flat: most pixels repeat their left neighbour's colour.
                    let p = word(c) & 0x00FF_FFFF;
                    if p != last {
                        last = p;
                        let [red, green, blue, _] = p.to_le_bytes();
                        ycc_last = ycc([red, green, blue]);
                    }
                    let [y, cb, cr] = ycc_last;
                    luma[(r % 8) * 8 + c % 8] = y;
                    (cb_row[c], cr_row[c]) = (cb, cr);
                }
            }
        }
        for (full, block) in [(&cb_full, &mut out.cb), (&cr_full, &mut out.cr)] {
            for cy in 0..8 {
                // Rows past the image's (even-padded) last chroma row repeat it. (Every MCU row holds an image
                // row, so that last chroma row is in this MCU.)
                let r = if inside || (y0 / 2 + cy) < chroma_rows { 2 * cy } else { 2 * (chroma_rows - 1 - y0 / 2) };
                for cx in 0..8 {
                    let [a, b] = [r, r + 1].map(|row| full[row][2 * cx] + full[row][2 * cx + 1]);
                    // libjpeg's ordered-dither bias: 1, 2, 1, 2, ... along each row.
                    block[cy * 8 + cx] = (a + b + 1 + (cx as i32 & 1)) >> 2;
                }
            }
        }
    }
}

/// The share of sampled 16x16 blocks (every fourth of every other row of blocks) that hold one colour: about 0.8
/// for the house world, 0 for a smooth-shaded render. Costs about 1/8 of a frame's flat tests.
#[cfg(any(test, feature = "turbojpeg"))]
pub(crate) fn flat_share(rgb: &[u8], width: usize, height: usize) -> f64 {
    let image = Image { rgb, width, height };
    let (mut flat, mut sampled) = (0u32, 0u32);
    for my in (0..height / 16).step_by(2) {
        for mx in (0..width / 16).step_by(4) {
            sampled += 1;
            flat += u32::from(image.flat_mcu(mx, my).is_some());
        }
    }
    if sampled == 0 { 1.0 } else { f64::from(flat) / f64::from(sampled) }
}

/// Writes the JPEG file for an RGB8 image (`rgb.len() == width * height * 3`, both sides at least 1 and at most
/// 65535) into `out`, which is cleared first.
pub(crate) fn encode(rgb: &[u8], width: usize, height: usize, quality: u8, out: &mut Vec<u8>) {
    // Built per frame on purpose: a few thousand instructions of a frame's ~4.4 M, and tables kept per thread and
    // used by reference measured slower (callgrind, encode_cost: 4.43-4.57 M against 4.36 M per frame).
    let tables = Tables::new(quality);
    out.clear();
    write_headers(out, width, height, &tables);
    let image = Image { rgb, width, height };
    let (mcus_x, mcus_y) = (width.div_ceil(16), height.div_ceil(16));
    // Luma blocks that exist: past them, libjpeg writes dummy blocks that repeat a neighbour's DC.
    let (luma_cols, luma_rows) = (width.div_ceil(8), height.div_ceil(8));
    let mut bits = BitWriter::new(out);
    let mut last_dc = [0i32; 3];
    let mut mcu = Mcu { luma: [[0; 64]; 4], cb: [0; 64], cr: [0; 64] };
    let [luma_div, chroma_div] = &tables.divisors;
    for my in 0..mcus_y {
        for mx in 0..mcus_x {
            bits.end_mcu();
            if let Some(colour) = image.flat_mcu(mx, my) {
                let [y, cb, cr] = ycc(colour);
                let dc = flat_dc(y, luma_div);
                for _ in 0..4 {
                    put_dc_block(&mut bits, dc, &mut last_dc[0], &tables.dc[0], &tables.ac[0]);
                }
                put_dc_block(&mut bits, flat_dc(cb, chroma_div), &mut last_dc[1], &tables.dc[1], &tables.ac[1]);
                put_dc_block(&mut bits, flat_dc(cr, chroma_div), &mut last_dc[2], &tables.dc[1], &tables.ac[1]);
                continue;
            }
            image.mcu(mx, my, &mut mcu);
            let mut dcs = [0i32; 4];
            for b in 0..4 {
                let (col, row) = (2 * mx + b % 2, 2 * my + b / 2);
                if row >= luma_rows {
                    // A dummy row: both blocks repeat the DC of the MCU's last block above.
                    dcs[b] = dcs[1];
                    put_dc_block(&mut bits, dcs[b], &mut last_dc[0], &tables.dc[0], &tables.ac[0]);
                } else if col >= luma_cols {
                    dcs[b] = dcs[b - 1];
                    put_dc_block(&mut bits, dcs[b], &mut last_dc[0], &tables.dc[0], &tables.ac[0]);
                } else {
                    dcs[b] = put_samples(&mut bits, &mcu.luma[b], &mut last_dc[0], luma_div, &tables, 0);
                }
            }
            put_samples(&mut bits, &mcu.cb, &mut last_dc[1], chroma_div, &tables, 1);
            put_samples(&mut bits, &mcu.cr, &mut last_dc[2], chroma_div, &tables, 1);
        }
    }
    bits.flush();
    out.extend_from_slice(&[0xFF, 0xD9]);
}

/// Codes one block of samples (a constant one without its transform); returns its quantised DC.
fn put_samples(
    bits: &mut BitWriter,
    samples: &[i32; 64],
    last_dc: &mut i32,
    divisors: &Divisors,
    tables: &Tables,
    table: usize,
) -> i32 {
    if samples.iter().all(|&s| s == samples[0]) {
        let dc = flat_dc(samples[0], divisors);
        put_dc_block(bits, dc, last_dc, &tables.dc[table], &tables.ac[table]);
        dc
    } else {
        let coef = transform(samples, divisors);
        put_block(bits, &coef, last_dc, &tables.dc[table], &tables.ac[table]);
        i32::from(coef[0])
    }
}

/// SOI, JFIF APP0, the two quantisation tables, SOF0 (three components, luma 2x2), the four Huffman tables and
/// SOS: the markers libjpeg-turbo writes, in its order.
fn write_headers(out: &mut Vec<u8>, width: usize, height: usize, tables: &Tables) {
    out.extend_from_slice(&[0xFF, 0xD8]);
    out.extend_from_slice(&[0xFF, 0xE0, 0, 16, b'J', b'F', b'I', b'F', 0, 1, 1, 0, 0, 1, 0, 1, 0, 0]);
    for (id, quant) in tables.quant.iter().enumerate() {
        out.extend_from_slice(&[0xFF, 0xDB, 0, 67, id as u8]);
        out.extend(NATURAL_ORDER.iter().map(|&k| quant[k] as u8));
    }
    let (w, h) = (width as u16, height as u16);
    out.extend_from_slice(&[0xFF, 0xC0, 0, 17, 8]);
    out.extend_from_slice(&h.to_be_bytes());
    out.extend_from_slice(&w.to_be_bytes());
    out.extend_from_slice(&[3, 1, 0x22, 0, 2, 0x11, 1, 3, 0x11, 1]);
    let dht: [(u8, &[u8; 16], &[u8]); 4] = [
        (0x00, &DC_LUMA_COUNTS, &DC_SYMBOLS),
        (0x10, &AC_LUMA_COUNTS, &AC_LUMA_SYMBOLS),
        (0x01, &DC_CHROMA_COUNTS, &DC_SYMBOLS),
        (0x11, &AC_CHROMA_COUNTS, &AC_CHROMA_SYMBOLS),
    ];
    for (class_id, counts, symbols) in dht {
        let len = (2 + 1 + 16 + symbols.len()) as u16;
        out.extend_from_slice(&[0xFF, 0xC4]);
        out.extend_from_slice(&len.to_be_bytes());
        out.push(class_id);
        out.extend_from_slice(counts);
        out.extend_from_slice(symbols);
    }
    out.extend_from_slice(&[0xFF, 0xDA, 0, 12, 3, 1, 0x00, 2, 0x11, 3, 0x11, 0, 63, 0]);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantising_by_reciprocal_is_rounded_division() {
        // libjpeg's own quantiser divides, rounding half away from zero; the reciprocal form must agree for every
        // divisor a table can hold (8 q, q from 1 to 255) and every coefficient an 8-bit DCT gives.
        for q in 1..=255u16 {
            let d = Divisors::new(&[q; 64]);
            let div = i32::from(q) * 8;
            for x in -16_384i32..=16_384 {
                let want = if x < 0 { -((-x + div / 2) / div) } else { (x + div / 2) / div };
                assert_eq!(i32::from(d.quantise_dc(x as i16)), want, "{x} / {div}");
            }
        }
    }

    #[test]
    fn flat_share_tells_flat_shaded_frames_from_smooth_ones() {
        let (w, h) = (640, 480);
        let flat: Vec<u8> =
            (0..w * h).flat_map(|i| if (i % w) < 300 { [200, 10, 10] } else { [10, 10, 200] }).collect();
        let smooth: Vec<u8> = (0..w * h).flat_map(|i| [(i % w / 3) as u8, (i / w / 2) as u8, 90]).collect();
        assert!(flat_share(&flat, w, h) > 0.9);
        assert_eq!(flat_share(&smooth, w, h), 0.0);
        assert_eq!(flat_share(&flat[..15 * 15 * 3], 15, 15), 1.0, "no whole block to sample: call it flat");
    }
}
