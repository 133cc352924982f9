//! The one owner of faer's dense kernels in the GP (exact and sparse,
//! [`crate::sparse`]): the Cholesky factorisations, the symmetric eigendecomposition,
//! the triangular solves and the matrix product, each followed by the reset of the AVX
//! state that faer's kernels leave dirty (see `clear_upper_simd_state`). Every solve
//! and product is sequential (`Par::Seq`): the matrices are small and the FMU's step
//! must not spawn threads.

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};

use super::GpError;

/// `b ← L⁻¹ b` for a lower-triangular `l`.
pub(crate) fn solve_lower_in_place(l: MatRef<'_, f64>, b: MatMut<'_, f64>) {
    solve_lower_triangular_in_place(l, b, Par::Seq);
    clear_upper_simd_state();
}

/// `b ← U⁻¹ b` for an upper-triangular `u` (such as `Lᵀ`).
pub(crate) fn solve_upper_in_place(u: MatRef<'_, f64>, b: MatMut<'_, f64>) {
    solve_upper_triangular_in_place(u, b, Par::Seq);
    clear_upper_simd_state();
}

/// `out ← α a b` (`Accum::Replace`) or `out ← out + α a b` (`Accum::Add`).
pub(crate) fn multiply(
    out: MatMut<'_, f64>,
    accum: Accum,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    alpha: f64,
) {
    matmul(out, accum, a, b, alpha, Par::Seq);
    clear_upper_simd_state();
}

/// The lower Cholesky factor of `k` as a new matrix, leaving `k` as it is; `None` if
/// `k` is not positive definite.
pub(crate) fn cholesky_of(k: &Mat<f64>) -> Option<Mat<f64>> {
    let l = k.llt(Side::Lower).ok().map(|llt| llt.L().to_owned());
    clear_upper_simd_state();
    l
}

/// The lower Cholesky factor of `k`, computed in `k`'s own storage: loading a library
/// holds one D×D matrix, not three (the matrix, the factorisation's copy and the
/// returned factor). The strict upper triangle is zeroed.
pub(crate) fn cholesky(mut k: Mat<f64>) -> Result<Mat<f64>, GpError> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor::{
        LltError, LltRegularization, cholesky_in_place, cholesky_in_place_scratch,
    };
    let d = k.nrows();
    let mut scratch = MemBuffer::new(cholesky_in_place_scratch::<f64>(
        d,
        Par::Seq,
        Default::default(),
    ));
    let factored = cholesky_in_place(
        k.as_mut(),
        LltRegularization::default(),
        Par::Seq,
        MemStack::new(&mut scratch),
        Default::default(),
    );
    clear_upper_simd_state();
    match factored {
        Ok(_) => {
            for j in 1..d {
                for i in 0..j {
                    k[(i, j)] = 0.0;
                }
            }
            Ok(k)
        }
        // The first non-positive pivot is the first demonstration at which the
        // factorisation breaks down.
        Err(LltError::NonPositivePivot { index }) => Err(GpError::NotPositiveDefinite { index }),
    }
}

/// The eigendecomposition `k = U diag(λ) Uᵀ` of a symmetric `k` (its lower triangle
/// is read): the eigenvalues in nondecreasing order and the eigenvectors as the
/// columns of U; `None` if the iteration does not converge.
pub(crate) fn symmetric_eigen(k: &Mat<f64>) -> Option<(Vec<f64>, Mat<f64>)> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{ComputeEigenvectors, self_adjoint_evd, self_adjoint_evd_scratch};
    let d = k.nrows();
    let mut vectors = Mat::zeros(d, d);
    let mut values = faer::diag::Diag::zeros(d);
    let mut scratch = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        d,
        ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    ));
    let solved = self_adjoint_evd(
        k.as_ref(),
        values.as_mut(),
        Some(vectors.as_mut()),
        Par::Seq,
        MemStack::new(&mut scratch),
        Default::default(),
    );
    clear_upper_simd_state();
    solved.ok()?;
    Some(((0..d).map(|i| values[i]).collect(), vectors))
}

/// Restores fast scalar floating point after a faer factorisation, solve or product.
///
/// faer's x86 matrix-product kernels (the `private-gemm-x86` assembly, also used
/// inside its blocked solves and factorisations) return without `vzeroupper`, leaving
/// the upper halves of the AVX registers dirty. Every non-VEX SSE instruction
/// afterwards — all of Rust's scalar `f64` code and libm's `exp` — then pays a
/// state-transition penalty (several times slower predictions and fits, measured in
/// docs/design.md §5). A compiler-generated AVX function clears the state on return,
/// and faer's vectorised norm of a small column is one; this needs no `unsafe`.
fn clear_upper_simd_state() {
    const PROBE: [f64; 16] = [0.0; 16];
    std::hint::black_box(faer::ColRef::from_slice(&PROBE).squared_norm_l2());
}
