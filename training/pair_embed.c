/* The training pass of weaver's ParT pair embedding in one kernel (training/fused_pair_embed.py).

   weaver's `PairEmbed` (sparse training path) computes four features of every particle pair
   (i >= j, both real: ln kT, ln z, ln DeltaR, ln m^2), runs them through an MLP of batch norms,
   1x1 convolutions and GELUs whose batch norms take their statistics over all pairs of the
   batch, and scatters the result into a symmetric [B, C, P, P] attention bias. In PyTorch each
   of those layers is a separate pass (and a separate backward pass) over tensors of a few
   hundred thousand pairs x 16 channels. Here each batch norm is one pass over the pairs in
   blocks that stay in cache, GELU and its slope come from one exponential, and the backward
   pass reads what the forward pass stored (gcc -O3 -ffast-math; the features without
   fast-math, see below).

   Layout: pairs in the order of weaver's `nonzero` (event, then i, then j <= i), in blocks of
   BLOCK pairs; an activation of C channels is stored block by block, channel-major within a
   block ([n_blocks][C][BLOCK]), so that every inner loop runs over the BLOCK pairs of one
   channel whatever the widths; the last block's unused rows hold zeros or are left out of the
   sums. Weights row-major [out][in]. Statistics are summed in double.

   Layers: dims[0] = 4 features, dims[k] the width of linear layer k (k = 1..n_linear). Batch
   norm 0 normalises the features, batch norm k the output z[k] of linear layer k; GELU follows
   batch norms 1..n_linear-1; linear layer k reads a[k-1] (a[0] = batch norm 0's output,
   a[k] = GELU(batch norm k)). */

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define MAX_CH 64
#define BLOCK 64
/* The weight gradients' float lanes go into double totals every FLUSH_BLOCKS blocks. */
#define FLUSH_BLOCKS 16

/* Fills `pairs` (event, i, j) in weaver's order; returns their number. */
int64_t pair_list(const float *mask, int n_events, int n_particles, int32_t *pairs) {
    int64_t n = 0;
    for (int e = 0; e < n_events; e++) {
        const float *m = mask + (int64_t)e * n_particles;
        for (int i = 0; i < n_particles; i++) {
            if (m[i] == 0.0f) continue;
            for (int j = 0; j <= i; j++) {
                if (m[j] == 0.0f) continue;
                pairs[3 * n] = e;
                pairs[3 * n + 1] = i;
                pairs[3 * n + 2] = j;
                n++;
            }
        }
    }
    return n;
}

/* weaver's pairwise_lv_fts_pp (4 outputs) in PyTorch's order of operations and without
   fast-math: self pairs and massless pairs sit on the clamps (Delta R = 0, m^2 <= 0), where a
   contracted multiply-add or a reassociated sum would leave rounding noise of the other sign. */
#pragma GCC push_options
#pragma GCC optimize("no-fast-math", "fp-contract=off")

/* pT, rapidity and phi of each particle of one event's vectors [4][n] (px, py, pz, E). */
static void particle_kinematics(const float *v, int n, float *pt, float *rap, float *phi) {
    for (int i = 0; i < n; i++) {
        float px = v[i], py = v[n + i], pz = v[2 * n + i], e = v[3 * n + i];
        float d = e - pz;
        pt[i] = sqrtf(px * px + py * py);
        rap[i] = 0.5f * logf(1.0f + (2.0f * pz) / (d > 1e-20f ? d : 1e-20f));
        phi[i] = atan2f(py, px);
    }
}

/* The four features' arguments, clamped as weaver clamps them (kT, z, Delta R, m^2): their
   logarithms are taken a block at a time (block_log). */
static void pair_feature_arguments(const float *v, int n, const float *pt, const float *rap, const float *phi, int i,
                                   int j, float *out) {
    const float pi = 3.14159265358979323846f, two_pi = 6.28318530717958647692f, eps = 1e-8f;
    /* torch.remainder(x, 2 pi) for x = phi_i - phi_j + pi in [-pi, 3 pi]: x - 2 pi is exact
       there (Sterbenz), as fmod is */
    float dphi = phi[i] - phi[j] + pi;
    if (dphi >= two_pi) dphi -= two_pi;
    if (dphi < 0.0f) dphi += two_pi;
    dphi -= pi;
    float drap = rap[i] - rap[j];
    float delta = sqrtf(drap * drap + dphi * dphi);
    float ptmin = pt[i] < pt[j] ? pt[i] : pt[j];
    float kt = ptmin * delta, sum = pt[i] + pt[j];
    float z = ptmin / (sum > eps ? sum : eps);
    float px = v[i] + v[j], py = v[n + i] + v[n + j], pz = v[2 * n + i] + v[2 * n + j];
    float en = v[3 * n + i] + v[3 * n + j];
    float m2 = en * en - (px * px + py * py + pz * pz);
    out[0] = kt > eps ? kt : eps;
    out[1] = z > eps ? z : eps;
    out[2] = delta > eps ? delta : eps;
    out[3] = m2 > eps ? m2 : eps;
}
#pragma GCC pop_options

/* Mean, biased variance and 1 / sqrt(var + eps) of channels from their sums over n. */
static void moments(const double *sum, const double *sq, int64_t n, int c, float eps, float *mean, float *rstd,
                    float *var) {
    for (int k = 0; k < c; k++) {
        double mu = sum[k] / (double)n, v = sq[k] / (double)n - mu * mu;
        if (v < 0.0) v = 0.0;
        mean[k] = (float)mu;
        var[k] = (float)v;
        rstd[k] = (float)(1.0 / sqrt(v + (double)eps));
    }
}

/* The blocks of activations and their operations: x[c * BLOCK + r] is channel c of pair r. */

/* Adds, per channel, the sums over the first `rows` pairs of x and of x * y to double totals. */
static void block_sums(const float *restrict x, const float *restrict y, int c, int rows, double *sum,
                       double *prod) {
    for (int k = 0; k < c; k++) {
        float s = 0.0f, q = 0.0f;
        for (int r = 0; r < rows; r++) {
            s += x[k * BLOCK + r];
            q += x[k * BLOCK + r] * y[k * BLOCK + r];
        }
        sum[k] += s;
        prod[k] += q;
    }
}

/* y = (x - mean) rstd, times gamma plus beta when gamma is given. */
static void block_normalise(const float *restrict x, int c, const float *mean, const float *rstd, const float *gamma,
                            const float *beta, float *restrict y) {
    for (int k = 0; k < c; k++) {
        float scale = gamma ? gamma[k] * rstd[k] : rstd[k];
        float shift = (gamma ? beta[k] : 0.0f) - mean[k] * scale;
        for (int r = 0; r < BLOCK; r++) y[k * BLOCK + r] = x[k * BLOCK + r] * scale + shift;
    }
}

/* x = ln x for the first `rows` pairs of each channel (the unused rows stay 0). */
static void block_log(float *restrict x, int c, int rows) {
    for (int k = 0; k < c; k++)
#pragma omp simd
        for (int r = 0; r < rows; r++) x[k * BLOCK + r] = logf(x[k * BLOCK + r]);
}

/* e^y for y <= 0, to a relative 2e-7: 2^n e^f with n = round(y / ln 2), f in [-ln 2 / 2,
   ln 2 / 2] (ln 2 in two parts), a degree-6 Taylor polynomial; arithmetic only, so that the
   loops around it vectorise. Below -87 it returns e^-87 (~1.6e-38) rather than 0. */
static inline float exp_nonpositive(float y) {
    y = y < -87.0f ? -87.0f : y;
    float n = floorf(y * 1.44269504088896341f + 0.5f);
    float f = (y - n * 0.693359375f) + n * 2.12194440e-4f;
    float p = 1.0f + f * (1.0f + f * (0.5f + f * (1.0f / 6 + f * (1.0f / 24 + f * (1.0f / 120 + f * (1.0f / 720))))));
    int32_t bits = ((int32_t)n + 127) << 23;
    float scale;
    memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

/* a = GELU(x) = x Phi(x) and slope = GELU'(x) = Phi(x) + x phi(x), from one exponential:
   Phi(x) = (1 + erf(x / sqrt 2)) / 2 with erf by Abramowitz and Stegun 7.1.26 (absolute error
   below 1.5e-7, as float's own rounding near 1), which needs e^(-x^2 / 2) = sqrt(2 pi) phi(x). */
static void block_gelu(const float *restrict x, int c, float *restrict a, float *restrict slope) {
    int count = c * BLOCK;
#pragma omp simd
    for (int k = 0; k < count; k++) {
        float v = x[k], u = fabsf(v) * 0.70710678118654752f;
        float e = exp_nonpositive(-u * u);
        float t = 1.0f / (1.0f + 0.3275911f * u);
        float tail = t * (0.254829592f + t * (-0.284496736f + t * (1.421413741f + t * (-1.453152027f + t * 1.061405429f))));
        float erf_abs = 1.0f - tail * e;
        float cdf = 0.5f + (v < 0.0f ? -0.5f : 0.5f) * erf_abs;
        a[k] = v * cdf;
        slope[k] = cdf + v * 0.39894228040143268f * e;
    }
}

/* z[o] = b[o] + sum_i w[o][i] a[i]. */
static void block_linear(const float *restrict a, int in, int out, const float *restrict w, const float *restrict b,
                         float *restrict z) {
    for (int o = 0; o < out; o++) {
        float acc[BLOCK];
        for (int r = 0; r < BLOCK; r++) acc[r] = b[o];
        for (int i = 0; i < in; i++) {
            float wi = w[o * in + i];
            for (int r = 0; r < BLOCK; r++) acc[r] += wi * a[i * BLOCK + r];
        }
        for (int r = 0; r < BLOCK; r++) z[o * BLOCK + r] = acc[r];
    }
}

/* da[i] = sum_o w[o][i] dz[o], times slope[i] when given (a GELU before the layer). */
static void block_input_grad(const float *restrict dz, int in, int out, const float *restrict w,
                             const float *restrict slope, float *restrict da) {
    for (int i = 0; i < in; i++) {
        float acc[BLOCK] = {0};
        for (int o = 0; o < out; o++) {
            float wo = w[o * in + i];
            for (int r = 0; r < BLOCK; r++) acc[r] += wo * dz[o * BLOCK + r];
        }
        if (slope)
            for (int r = 0; r < BLOCK; r++) da[i * BLOCK + r] = acc[r] * slope[i * BLOCK + r];
        else
            for (int r = 0; r < BLOCK; r++) da[i * BLOCK + r] = acc[r];
    }
}

/* Lanes of partial sums: acc[(o * in + i) * LANES + l] += sum over the rows r = l mod LANES of
   dz[o][r] a[i][r], and bias[o * LANES + l] likewise of dz[o][r]. Vertical sums, one vector per
   weight, with no horizontal sum per block; flush_lanes adds them into double totals. */
#define LANES 8
static void block_weight_grad(const float *restrict dz, const float *restrict a, int in, int out,
                              float *restrict acc, float *restrict bias) {
    for (int o = 0; o < out; o++) {
        const float *d = dz + o * BLOCK;
        float *sb = bias + o * LANES;
        for (int r = 0; r < BLOCK; r += LANES)
            for (int l = 0; l < LANES; l++) sb[l] += d[r + l];
        for (int i = 0; i < in; i++) {
            const float *x = a + i * BLOCK;
            float s[LANES];
            for (int l = 0; l < LANES; l++) s[l] = acc[(o * in + i) * LANES + l];
            for (int r = 0; r < BLOCK; r += LANES)
                for (int l = 0; l < LANES; l++) s[l] += d[r + l] * x[r + l];
            for (int l = 0; l < LANES; l++) acc[(o * in + i) * LANES + l] = s[l];
        }
    }
}

/* total[e] += the lanes of acc[e]; acc zeroed. */
static void flush_lanes(float *acc, int count, double *total) {
    for (int e = 0; e < count; e++) {
        double s = 0.0;
        for (int l = 0; l < LANES; l++) s += acc[e * LANES + l];
        total[e] += s;
    }
    memset(acc, 0, sizeof(float) * count * LANES);
}

static int block_rows(int64_t block, int64_t n_pairs) {
    int64_t left = n_pairs - block * BLOCK;
    return left < BLOCK ? (int)left : BLOCK;
}

/* The rows of n_pairs pairs in whole blocks: the caller's buffers of C channels hold C times
   that many floats. */
int64_t pair_rows(int64_t n_pairs) { return (n_pairs + BLOCK - 1) / BLOCK * BLOCK; }

static int64_t pair_blocks(int64_t n_pairs) { return pair_rows(n_pairs) / BLOCK; }

/* Forward. z[k] ([n_blocks][dims[k]][BLOCK], k = 0..n_linear) receives the pre-norm
   activations (z[0] the features), act[k] and slope[k] (k = 1..n_linear-1) GELU and its slope
   after batch norm k, mean / rstd / var ([n_linear + 1][MAX_CH]) the batch statistics, y
   ([n_events][dims[n_linear]][P][P], zeroed by the caller) the symmetric bias. Returns 0, or -1
   when out of memory. */
int pair_embed_forward(const float *vectors, int n_particles, const int32_t *pairs, int64_t n_pairs,
                       const int *dims, int n_linear, const float *const *w, const float *const *b,
                       const float *const *gamma, const float *const *beta, float eps, float *const *z,
                       float *const *act, float *const *slope, float *mean, float *rstd, float *var, float *y) {
    double sum[MAX_CH], sq[MAX_CH];
    float tmp[MAX_CH * BLOCK];
    int n = n_particles, c_out = dims[n_linear];
    int64_t pp = (int64_t)n * n, n_blocks = pair_blocks(n_pairs);
    float *kin = malloc(sizeof(float) * 3 * (size_t)n);
    if (!kin) return -1;
    memset(sum, 0, sizeof sum);
    memset(sq, 0, sizeof sq);
    int event = -1;
    for (int64_t blk = 0; blk < n_blocks; blk++) {
        int rows = block_rows(blk, n_pairs);
        float *x = z[0] + blk * dims[0] * BLOCK, f[MAX_CH];
        memset(x, 0, sizeof(float) * dims[0] * BLOCK);
        for (int r = 0; r < rows; r++) {
            const int32_t *q = pairs + 3 * (blk * BLOCK + r);
            const float *v = vectors + (int64_t)q[0] * 4 * n;
            if (q[0] != event) {
                event = q[0];
                particle_kinematics(v, n, kin, kin + n, kin + 2 * n);
            }
            pair_feature_arguments(v, n, kin, kin + n, kin + 2 * n, q[1], q[2], f);
            for (int c = 0; c < dims[0]; c++) x[c * BLOCK + r] = f[c];
        }
        block_log(x, dims[0], rows);
        block_sums(x, x, dims[0], rows, sum, sq);
    }
    free(kin);
    moments(sum, sq, n_pairs, dims[0], eps, mean, rstd, var);
    for (int k = 1; k <= n_linear; k++) {
        int in = dims[k - 1], out = dims[k];
        memset(sum, 0, sizeof sum);
        memset(sq, 0, sizeof sq);
        for (int64_t blk = 0; blk < n_blocks; blk++) {
            int rows = block_rows(blk, n_pairs);
            block_normalise(z[k - 1] + blk * in * BLOCK, in, mean + (k - 1) * MAX_CH, rstd + (k - 1) * MAX_CH,
                            gamma[k - 1], beta[k - 1], tmp);
            const float *a = tmp;
            if (k > 1) {
                block_gelu(tmp, in, act[k - 1] + blk * in * BLOCK, slope[k - 1] + blk * in * BLOCK);
                a = act[k - 1] + blk * in * BLOCK;
            }
            float *zk = z[k] + blk * out * BLOCK;
            block_linear(a, in, out, w[k - 1], b[k - 1], zk);
            block_sums(zk, zk, out, rows, sum, sq);
        }
        moments(sum, sq, n_pairs, out, eps, mean + k * MAX_CH, rstd + k * MAX_CH, var + k * MAX_CH);
    }
    for (int64_t blk = 0; blk < n_blocks; blk++) {
        int rows = block_rows(blk, n_pairs);
        block_normalise(z[n_linear] + blk * c_out * BLOCK, c_out, mean + n_linear * MAX_CH, rstd + n_linear * MAX_CH,
                        gamma[n_linear], beta[n_linear], tmp);
        for (int r = 0; r < rows; r++) {
            const int32_t *q = pairs + 3 * (blk * BLOCK + r);
            float *ye = y + (int64_t)q[0] * c_out * pp;
            for (int c = 0; c < c_out; c++) {
                ye[c * pp + (int64_t)q[1] * n + q[2]] = tmp[c * BLOCK + r];
                ye[c * pp + (int64_t)q[2] * n + q[1]] = tmp[c * BLOCK + r];
            }
        }
    }
    return 0;
}

/* Backward. dy as y; g and g_next two [n_blocks][max(dims)][BLOCK] scratch buffers; the
   gradients of the weights, biases, gammas and betas are written (not added). With g =
   dL/d(batch norm k's output), zero on unused rows, s1 = sum g and s2 = sum g zhat (zhat the
   normalised z[k]): dgamma = s2, dbeta = s1, dz = gamma rstd (g - s1 / N - zhat s2 / N).
   Returns 0, or -1 when out of memory. */
int pair_embed_backward(const float *dy, int n_particles, const int32_t *pairs, int64_t n_pairs, const int *dims,
                         int n_linear, const float *const *w, const float *const *gamma, const float *const *beta,
                         float *const *z, float *const *act, float *const *slope, const float *mean,
                         const float *rstd, float *g, float *g_next, float *const *dw, float *const *db,
                         float *const *dgamma, float *const *dbeta) {
    double s1[MAX_CH], s2[MAX_CH];
    float zhat[MAX_CH * BLOCK], a0[MAX_CH * BLOCK], dz[MAX_CH * BLOCK];
    float *dw_lanes = malloc(sizeof(float) * MAX_CH * MAX_CH * LANES), db_lanes[MAX_CH * LANES];
    if (!dw_lanes) return -1;
    int n = n_particles, c_out = dims[n_linear];
    int64_t pp = (int64_t)n * n, n_blocks = pair_blocks(n_pairs);
    /* gather: an off-diagonal pair's value sits at (i, j) and (j, i); on the diagonal weaver's
       second write replaced the first, so it has one gradient */
    memset(s1, 0, sizeof s1);
    memset(s2, 0, sizeof s2);
    for (int64_t blk = 0; blk < n_blocks; blk++) {
        int rows = block_rows(blk, n_pairs);
        float *gb = g + blk * c_out * BLOCK;
        memset(gb, 0, sizeof(float) * c_out * BLOCK);
        for (int r = 0; r < rows; r++) {
            const int32_t *q = pairs + 3 * (blk * BLOCK + r);
            const float *de = dy + (int64_t)q[0] * c_out * pp;
            for (int c = 0; c < c_out; c++) {
                float v = de[c * pp + (int64_t)q[1] * n + q[2]];
                if (q[1] != q[2]) v += de[c * pp + (int64_t)q[2] * n + q[1]];
                gb[c * BLOCK + r] = v;
            }
        }
        block_normalise(z[n_linear] + blk * c_out * BLOCK, c_out, mean + n_linear * MAX_CH, rstd + n_linear * MAX_CH,
                        NULL, NULL, zhat);
        block_sums(gb, zhat, c_out, rows, s1, s2);
    }
    for (int k = n_linear; k >= 1; k--) {
        int in = dims[k - 1], out = dims[k];
        const float *mu = mean + k * MAX_CH, *rs = rstd + k * MAX_CH;
        const float *mu_in = mean + (k - 1) * MAX_CH, *rs_in = rstd + (k - 1) * MAX_CH;
        float c1[MAX_CH], c2[MAX_CH], scale[MAX_CH];
        double dwk[MAX_CH * MAX_CH], dbk[MAX_CH], t1[MAX_CH], t2[MAX_CH];
        for (int c = 0; c < out; c++) {
            dgamma[k][c] = (float)s2[c];
            dbeta[k][c] = (float)s1[c];
            scale[c] = gamma[k][c] * rs[c];
            c1[c] = (float)(s1[c] / (double)n_pairs);
            c2[c] = (float)(s2[c] / (double)n_pairs);
        }
        memset(dwk, 0, sizeof(double) * out * in);
        memset(dbk, 0, sizeof dbk);
        memset(dw_lanes, 0, sizeof(float) * out * in * LANES);
        memset(db_lanes, 0, sizeof(float) * out * LANES);
        memset(t1, 0, sizeof t1);
        memset(t2, 0, sizeof t2);
        for (int64_t blk = 0; blk < n_blocks; blk++) {
            int rows = block_rows(blk, n_pairs);
            const float *gk = g + blk * out * BLOCK;
            block_normalise(z[k] + blk * out * BLOCK, out, mu, rs, NULL, NULL, zhat);
            for (int c = 0; c < out; c++) {
                for (int r = 0; r < BLOCK; r++)
                    dz[c * BLOCK + r] = scale[c] * (gk[c * BLOCK + r] - c1[c] - zhat[c * BLOCK + r] * c2[c]);
                for (int r = rows; r < BLOCK; r++) dz[c * BLOCK + r] = 0.0f;
            }
            const float *a = a0;
            if (k > 1)
                a = act[k - 1] + blk * in * BLOCK;
            else
                block_normalise(z[0] + blk * in * BLOCK, in, mu_in, rs_in, gamma[0], beta[0], a0);
            block_weight_grad(dz, a, in, out, dw_lanes, db_lanes);
            if (blk % FLUSH_BLOCKS == FLUSH_BLOCKS - 1 || blk == n_blocks - 1) {
                flush_lanes(dw_lanes, out * in, dwk);
                flush_lanes(db_lanes, out, dbk);
            }
            float *gn = g_next + blk * in * BLOCK;
            block_input_grad(dz, in, out, w[k - 1], k > 1 ? slope[k - 1] + blk * in * BLOCK : NULL, gn);
            block_normalise(z[k - 1] + blk * in * BLOCK, in, mu_in, rs_in, NULL, NULL, zhat);
            block_sums(gn, zhat, in, BLOCK, t1, t2);
        }
        for (int e = 0; e < out * in; e++) dw[k - 1][e] = (float)dwk[e];
        for (int c = 0; c < out; c++) db[k - 1][c] = (float)dbk[c];
        memcpy(s1, t1, sizeof s1);
        memcpy(s2, t2, sizeof s2);
        float *swap = g;
        g = g_next;
        g_next = swap;
    }
    for (int c = 0; c < dims[0]; c++) {
        dgamma[0][c] = (float)s2[c];
        dbeta[0][c] = (float)s1[c];
    }
    free(dw_lanes);
    return 0;
}
