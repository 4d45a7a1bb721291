//! Every product path this CPU has, against f64, and the tiles against their defined order of operations.

use crate::{gelu_scalar, product_on, Isa, Mat, MatMut, Ops, Panels, Weight, PANEL};

/// Deterministic values in [−1, 1).
fn values(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
    (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        })
        .collect()
}

fn at(x: Mat<'_>, r: usize, c: usize) -> f32 {
    x.data[r * x.rs + c * x.cs]
}

/// (rows, cols, inner) around the tile, strip and panel sizes of both tile shapes, around the rows from
/// which an unpacked operand is packed (48) and the inner block (256), and a product large enough to run
/// in parallel, one of several row tasks (240 rows each at most).
const SHAPES: [(usize, usize, usize); 9] = [
    (1, 1, 1),
    (13, 33, 7),
    (89, 256, 64),
    (97, 17, 300),
    (25, 48, 5),
    (7, 1141, 3),
    (200, 80, 96),
    (50, 40, 600),
    (251, 40, 270),
];

/// One case: operand layouts, what the product applies, and whether the weight is packed.
#[derive(Clone, Copy, Debug)]
struct Case {
    a_col_major: bool,
    b_transposed: bool,
    accumulate: bool,
    bias: bool,
    gelu: bool,
    packed: bool,
    /// First column of the weight used (a multiple of PANEL, as packed products require).
    first: usize,
}

impl Case {
    /// The case whose flags are the words of `flags` (field names), from column `first`.
    fn new(flags: &str, first: usize) -> Self {
        let has = |name: &str| flags.split_whitespace().any(|f| f == name);
        Self {
            a_col_major: has("a_col_major"),
            b_transposed: has("b_transposed"),
            accumulate: has("accumulate"),
            bias: has("bias"),
            gelu: has("gelu"),
            packed: has("packed"),
            first,
        }
    }

    fn all() -> [Case; 6] {
        [
            Case::new("", 0),
            Case::new("a_col_major accumulate bias", 0),
            Case::new("b_transposed accumulate gelu", 0),
            Case::new("a_col_major b_transposed bias gelu", 0),
            Case::new("bias gelu packed", 0),
            Case::new("a_col_major accumulate bias packed", PANEL),
        ]
    }
}

/// Runs `case` at shape (m, n, k) on `isa`: the `dst` buffer (rows `n + 5` apart, so columns past `n`
/// must stay untouched), the start it had, and the operands as views.
fn run(isa: Isa, (m, n, k): (usize, usize, usize), case: Case, check: impl Fn(&Check<'_>)) {
    let width = case.first + n;
    let (a_data, b_data) = (values(m * k, 1), values(k * (width + 3), 2));
    let a = if case.a_col_major {
        Mat { data: &a_data, rows: m, cols: k, rs: 1, cs: m }
    } else {
        Mat::rows(&a_data, m, k, k)
    };
    let full = if case.b_transposed {
        Mat { data: &b_data, rows: k, cols: width, rs: 1, cs: k }
    } else {
        Mat::rows(&b_data, k, width, width + 3)
    };
    let offset = case.first * full.cs;
    let b = Mat { data: &full.data[offset..], cols: n, ..full };
    let panels = Panels::pack(full);
    let bias_data = values(width, 5);
    let bias = case.bias.then(|| &bias_data[case.first..]);
    let ld = n + 5;
    let start = values(m * ld, 3);
    let mut c = start.clone();
    let packed = case.packed.then_some((&panels, case.first / PANEL));
    let ops = Ops { accumulate: case.accumulate, bias, gelu: case.gelu };
    product_on(isa, MatMut::rows(&mut c, m, n, ld), a, Weight { mat: b, packed }, ops);
    check(&Check { m, n, k, ld, a, b, bias, case, start: &start, got: &c });
}

struct Check<'a> {
    m: usize,
    n: usize,
    k: usize,
    ld: usize,
    a: Mat<'a>,
    b: Mat<'a>,
    bias: Option<&'a [f32]>,
    case: Case,
    start: &'a [f32],
    got: &'a [f32],
}

impl Check<'_> {
    /// Element (r, j) as the tiles define it: start (when accumulating) + bias, then one fused
    /// multiply-add per k in increasing k, then GELU.
    fn tile_order(&self, r: usize, j: usize) -> f32 {
        let start = if self.case.accumulate { self.start[r * self.ld + j] } else { 0.0 };
        let mut v = start + self.bias.map_or(0.0, |b| b[j]);
        for q in 0..self.k {
            v = at(self.a, r, q).mul_add(at(self.b, q, j), v);
        }
        if self.case.gelu {
            gelu_scalar(v)
        } else {
            v
        }
    }

    fn f64(&self, r: usize, j: usize) -> f64 {
        let start = if self.case.accumulate { self.start[r * self.ld + j] as f64 } else { 0.0 };
        let dot: f64 = (0..self.k).map(|q| at(self.a, r, q) as f64 * at(self.b, q, j) as f64).sum();
        let y = start + self.bias.map_or(0.0, |b| b[j] as f64) + dot;
        if self.case.gelu {
            0.5 * y * (1.0 + libm::erf(y / std::f64::consts::SQRT_2))
        } else {
            y
        }
    }
}

#[test]
fn every_path_matches_f64_on_every_tile_edge_stride_and_operation() {
    for isa in Isa::supported_all() {
        for shape in SHAPES {
            for case in Case::all() {
                run(isa, shape, case, |c| {
                    for r in 0..c.m {
                        for j in 0..c.ld {
                            let got = c.got[r * c.ld + j];
                            if j >= c.n {
                                assert_eq!(
                                    got,
                                    c.start[r * c.ld + j],
                                    "{isa} {shape:?} {case:?}: [{r},{j}] written"
                                );
                                continue;
                            }
                            let want = c.f64(r, j);
                            let tol = 1e-4 * (1.0 + want.abs());
                            assert!(
                                (got as f64 - want).abs() < tol,
                                "{isa} {shape:?} {case:?} [{r},{j}]: {got} vs {want}"
                            );
                        }
                    }
                })
            }
        }
    }
}

#[test]
fn tiles_give_the_same_bits_on_every_instruction_set() {
    let tiled: Vec<Isa> = Isa::supported_all().into_iter().filter(|i| i.has_tiles()).collect();
    if tiled.is_empty() {
        return eprintln!("skipped: this CPU has neither AVX-512F nor AVX2 with FMA");
    }
    for isa in tiled {
        for shape in SHAPES {
            for case in Case::all() {
                run(isa, shape, case, |c| {
                    for r in 0..c.m {
                        for j in 0..c.n {
                            let (got, want) = (c.got[r * c.ld + j], c.tile_order(r, j));
                            assert_eq!(
                                got.to_bits(),
                                want.to_bits(),
                                "{isa} {shape:?} {case:?} [{r},{j}]: {got} vs {want}"
                            );
                        }
                    }
                })
            }
        }
    }
}
