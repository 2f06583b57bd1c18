/* MAC against closed forms: orthogonal shapes, scaled copies, a known angle, doublets rotated by
 * a known angle; the Hungarian pairing against brute force; COMAC; the tire model's families. */
#include <complex.h>
#include <string.h>
#include <unistd.h>

#include "ema_test.h"
#include "ema.h"
#include "ema/mac.h"
#include "ema/tire.h"

static ema_mode_set *new_set(size_t n_modes, size_t n_dof)
{
    ema_mode_set *s;
    assert_int_equal(ema_mode_set_alloc(&s, n_modes, n_dof, NULL), EMA_OK);
    for (size_t j = 0; j < n_dof; j++) {
        s->dof_node[j] = (int)j + 1;
        s->dof_dir[j] = EMA_DIR_RADIAL;
    }
    for (size_t k = 0; k < n_modes; k++)
        s->modes[k].frequency_hz = 40.0 + 17.3 * (double)k;
    return s;
}

static ema_mode_set *random_set(size_t n_modes, size_t n_dof, uint64_t *seed)
{
    ema_mode_set *s = new_set(n_modes, n_dof);
    for (size_t k = 0; k < n_modes; k++)
        for (size_t j = 0; j < n_dof; j++)
            s->modes[k].shape[j] = ema_test_randn(seed) + I * ema_test_randn(seed);
    return s;
}

static void orthogonal_shapes_give_identity(void **state)
{
    (void)state;
    /* DFT vectors: complex, mutually orthogonal. */
    enum { N = 7 };
    ema_mode_set *s = new_set(N, N);
    for (size_t k = 0; k < N; k++)
        for (size_t j = 0; j < N; j++)
            s->modes[k].shape[j] = cexp(2 * M_PI * I * (double)(j * k) / N) * (1.0 + 0.3 * k);
    ema_mac_result *r;
    ema_error err;
    assert_int_equal(ema_mac_compute(s, NULL, NULL, &r, &err), EMA_OK);
    assert_int_equal(r->n_a, N);
    assert_int_equal(r->n_b, N);
    assert_int_equal(r->n_dof, N);
    assert_int_equal(r->n_pairs, 0);
    for (size_t i = 0; i < N; i++)
        for (size_t j = 0; j < N; j++)
            assert_close(r->mac[i + j * N], i == j ? 1.0 : 0.0, 0, 1e-13);
    ema_mac_result_free(r);
    ema_mode_set_free(s);
}

static void scaled_rotated_copies_give_one(void **state)
{
    (void)state;
    uint64_t seed = 42;
    ema_mode_set *a = random_set(5, 9, &seed), *b = new_set(5, 9);
    for (size_t k = 0; k < 5; k++) {
        double complex c = (0.2 + 3.7 * ema_test_rand(&seed)) * cexp(I * 6.28 * ema_test_rand(&seed));
        for (size_t j = 0; j < 9; j++)
            b->modes[k].shape[j] = c * a->modes[k].shape[j];
        assert_close(ema_mac_value(a->modes[k].shape, b->modes[k].shape, 9), 1.0, 1e-13, 0);
    }
    ema_mac_result *r;
    assert_int_equal(ema_mac_compute(a, b, NULL, &r, NULL), EMA_OK);
    assert_int_equal(r->n_pairs, 5);
    for (size_t p = 0; p < 5; p++) {
        assert_int_equal(r->pairs[p].a, p);
        assert_int_equal(r->pairs[p].b, p);
        assert_close(r->pairs[p].mac, 1.0, 1e-13, 0);
        assert_false(r->pairs[p].below);
        assert_close(r->pairs[p].df_pct, 0, 0, 1e-12);
    }
    /* COMAC of a set with its (scaled) copy is 1 at every DOF. */
    for (size_t d = 0; d < 9; d++)
        assert_close(r->comac[d], 1.0, 1e-12, 0);
    ema_mac_result_free(r);
    ema_mode_set_free(a);
    ema_mode_set_free(b);
}

static void known_angle_gives_cos_squared(void **state)
{
    (void)state;
    enum { N = 6 };
    uint64_t seed = 7;
    double u[N], w[N];
    for (int j = 0; j < N; j++)
        u[j] = ema_test_randn(&seed), w[j] = ema_test_randn(&seed);
    /* w orthogonal to u, both unit. */
    double uu = 0, uw = 0, ww = 0;
    for (int j = 0; j < N; j++)
        uu += u[j] * u[j], uw += u[j] * w[j];
    for (int j = 0; j < N; j++)
        w[j] -= uw / uu * u[j];
    for (int j = 0; j < N; j++)
        ww += w[j] * w[j];
    const double angles[] = {0.0, 0.3, 0.7853981633974483, 1.2, 1.5707963267948966, 2.385};
    for (size_t t = 0; t < sizeof angles / sizeof angles[0]; t++) {
        double complex a[N], b[N];
        for (int j = 0; j < N; j++) {
            a[j] = 2.5 * u[j] / sqrt(uu);
            b[j] = cos(angles[t]) * u[j] / sqrt(uu) + sin(angles[t]) * w[j] / sqrt(ww);
        }
        double c = cos(angles[t]);
        assert_close(ema_mac_value(a, b, N), c * c, 1e-12, 1e-15);
    }
    double complex z[N] = {0};
    assert_true(isnan(ema_mac_value(z, z, N)));
}

/* Brute-force best total over all injective maps rows -> columns (rows <= cols). */
static double brute(const double *s, size_t nr, size_t nc, size_t row, unsigned used)
{
    if (row == nr)
        return 0;
    double best = -INFINITY;
    for (size_t j = 0; j < nc; j++)
        if (!(used & (1u << j))) {
            double v = s[row + j * nr] + brute(s, nr, nc, row + 1, used | (1u << j));
            if (v > best)
                best = v;
        }
    return best;
}

static void hungarian_matches_brute_force(void **state)
{
    (void)state;
    uint64_t seed = 2024;
    for (int trial = 0; trial < 300; trial++) {
        size_t nr = 1 + (size_t)(ema_test_rand(&seed) * 6), nc = 1 + (size_t)(ema_test_rand(&seed) * 6);
        double s[36], t[36];
        for (size_t i = 0; i < nr * nc; i++)
            s[i] = trial % 3 == 0 ? floor(4 * ema_test_rand(&seed)) / 4 : ema_test_rand(&seed);
        long col[6];
        assert_int_equal(ema_mac_assign(s, nr, nc, col, NULL), EMA_OK);
        double total = 0;
        unsigned used = 0;
        size_t n_assigned = 0;
        for (size_t i = 0; i < nr; i++) {
            if (col[i] < 0)
                continue;
            assert_true(col[i] < (long)nc);
            assert_false(used & (1u << col[i]));
            used |= 1u << col[i];
            total += s[i + (size_t)col[i] * nr];
            n_assigned++;
        }
        assert_int_equal(n_assigned, nr < nc ? nr : nc);
        double best;
        if (nr <= nc) {
            best = brute(s, nr, nc, 0, 0);
        } else {
            for (size_t i = 0; i < nr; i++)
                for (size_t j = 0; j < nc; j++)
                    t[j + i * nc] = s[i + j * nr];
            best = brute(t, nc, nr, 0, 0);
        }
        assert_close(total, best, 1e-12, 1e-12);
    }
    double bad[2] = {0.5, NAN};
    long col[2];
    assert_int_equal(ema_mac_assign(bad, 1, 2, col, NULL), EMA_EINVAL);
    assert_int_equal(ema_mac_assign(bad, 0, 2, col, NULL), EMA_EINVAL);
}

static void permuted_sets_are_paired_back(void **state)
{
    (void)state;
    uint64_t seed = 99;
    enum { NM = 6, ND = 14 };
    ema_mode_set *a = random_set(NM, ND, &seed), *b = new_set(NM + 2, ND);
    const size_t perm[NM] = {3, 0, 5, 1, 7, 2}; /* B positions of A's modes; 4 and 6 extra */
    for (size_t k = 0; k < NM; k++) {
        ema_mode *m = &b->modes[perm[k]];
        m->frequency_hz = a->modes[k].frequency_hz * 1.03;
        m->index = (int)perm[k] + 1;
        for (size_t j = 0; j < ND; j++)
            m->shape[j] = -1.7 * a->modes[k].shape[j] + 0.05 * ema_test_randn(&seed);
    }
    for (size_t j = 0; j < ND; j++) {
        b->modes[4].shape[j] = ema_test_randn(&seed);
        b->modes[6].shape[j] = ema_test_randn(&seed) * I;
    }
    ema_mac_config cfg;
    ema_mac_config_default(&cfg);
    cfg.doublet_rel_tol = 0;
    ema_mac_result *r;
    assert_int_equal(ema_mac_compute(a, b, &cfg, &r, NULL), EMA_OK);
    assert_int_equal(r->n_pairs, NM);
    for (size_t p = 0; p < NM; p++) {
        assert_int_equal(r->pairs[p].a, p);
        assert_int_equal(r->pairs[p].b, perm[p]);
        assert_int_equal(r->pairs[p].index_b, (int)perm[p] + 1);
        assert_close(r->pairs[p].df_pct, 3.0, 1e-9, 0);
        assert_true(r->pairs[p].mac > 0.95);
    }
    ema_mac_result_free(r);
    /* Rows > columns: B against A. */
    assert_int_equal(ema_mac_compute(b, a, &cfg, &r, NULL), EMA_OK);
    assert_int_equal(r->n_pairs, NM);
    for (size_t p = 0; p < NM; p++)
        assert_int_equal(r->pairs[p].b, (size_t)(p == 0 ? 1 : p == 1 ? 3 : p == 2 ? 5 : p == 3 ? 0 : p == 4 ? 2 : 4));
    ema_mac_result_free(r);
    ema_mode_set_free(a);
    ema_mode_set_free(b);
}

/* Ring of n_pts points; a measured shape cos(n (theta - phi)) against the model doublet
 * {cos n theta, sin n theta}: plain MAC cos^2(n phi), subspace MAC 1. */
static void doublet_subspace(void **state)
{
    (void)state;
    enum { NP = 16, NW = 3 };
    const double phi = 0.4123; /* rad */
    ema_mode_set *meas = new_set(1, NP), *model = new_set(3, NP);
    for (size_t j = 0; j < NP; j++) {
        double th = 2 * M_PI * (double)j / NP;
        meas->modes[0].shape[j] = cos(NW * (th - phi)) * (1 + 0.01 * I);
        model->modes[0].shape[j] = 0.9 * cos(NW * th);
        model->modes[1].shape[j] = -1.3 * sin(NW * th);
        model->modes[2].shape[j] = cos(5 * th);
    }
    meas->modes[0].frequency_hz = 80.2;
    for (int k = 0; k < 2; k++) {
        model->modes[k].frequency_hz = 81.0;
        strcpy(model->modes[k].family, "same-direction");
        model->modes[k].n = NW;
    }
    model->modes[2].frequency_hz = 114.0;
    double c = cos(NW * phi);
    assert_close(ema_mac_value(meas->modes[0].shape, model->modes[0].shape, NP), c * c, 1e-12, 0);
    double complex proj[NP];
    assert_close(ema_mac_subspace(meas->modes[0].shape, model->modes[0].shape,
                                  model->modes[1].shape, NP, proj),
                 1.0, 1e-12, 0);
    for (size_t j = 0; j < NP; j++)
        assert_close(cabs(proj[j] - meas->modes[0].shape[j]), 0, 0, 1e-12);
    /* Collinear basis: falls back to the plain MAC. */
    assert_close(ema_mac_subspace(meas->modes[0].shape, model->modes[0].shape,
                                  model->modes[0].shape, NP, NULL),
                 c * c, 1e-12, 0);

    int partner[3];
    ema_mac_doublets(model, 0.002, partner);
    assert_int_equal(partner[0], 1);
    assert_int_equal(partner[1], 0);
    assert_int_equal(partner[2], -1);

    ema_mac_result *r;
    assert_int_equal(ema_mac_compute(meas, model, NULL, &r, NULL), EMA_OK);
    assert_close(r->mac[0], 1.0, 1e-12, 0);
    assert_close(r->mac[1], 1.0, 1e-12, 0);
    assert_close(r->mac[2], 0.0, 0, 1e-12);
    assert_int_equal(r->n_pairs, 1);
    assert_true(r->pairs[0].doublet);
    assert_close(r->pairs[0].mac, 1.0, 1e-12, 0);
    for (size_t d = 0; d < NP; d++)
        assert_close(r->comac[d], 1.0, 1e-12, 0);
    ema_mac_result_free(r);
    /* Without doublet handling the plain value comes back. */
    ema_mac_config cfg;
    ema_mac_config_default(&cfg);
    cfg.doublets = 0;
    assert_int_equal(ema_mac_compute(meas, model, &cfg, &r, NULL), EMA_OK);
    assert_close(r->mac[0], c * c, 1e-12, 0);
    assert_false(r->pairs[0].doublet);
    ema_mac_result_free(r);

    /* Doublets by frequency when family and n are unknown. */
    ema_mode_set *f = new_set(4, 2);
    const double fr[4] = {100.0, 100.15, 130.0, 100.6};
    for (int k = 0; k < 4; k++)
        f->modes[k].frequency_hz = fr[k];
    int pf[4];
    ema_mac_doublets(f, 0.002, pf);
    assert_int_equal(pf[0], 1);
    assert_int_equal(pf[1], 0);
    assert_int_equal(pf[2], -1);
    assert_int_equal(pf[3], -1);
    ema_mode_set_free(f);
    ema_mode_set_free(meas);
    ema_mode_set_free(model);
}

/* Split doublets of a non-uniform ring: members cos(n (theta - psi)) and sin(n (theta - psi))
 * at f and f (1 + split). B is A with its modes permuted, scaled by complex factors and its DOFs
 * listed in another order. Resolved apart (split beyond the half-power bandwidth): plain MAC, the
 * members orthogonal (MAC 0 across). Not resolved: subspace MAC (1 across), but each member
 * still pairs with its own copy. */
static void split_doublets_pair_one_by_one(void **state)
{
    (void)state;
    enum { NP = 24, NM = 8 };
    /* n, split (fraction), damping ratio, orientation psi (rad) of the four doublets */
    const int wn[4] = {1, 2, 3, 5};
    const double split[4] = {0.035, 0.004, 0.012, 0.0};
    const double zeta[4] = {0.004, 0.02, 0.003, 0.02};
    const double psi[4] = {0.31, -0.87, 1.13, 0.0};
    const size_t perm[NM] = {5, 2, 7, 0, 3, 6, 1, 4}; /* B's mode k is A's mode perm[k] */
    ema_mode_set *a = new_set(NM, NP), *b = new_set(NM, NP);
    for (int d = 0; d < 4; d++)
        for (int m = 0; m < 2; m++) {
            ema_mode *md = &a->modes[2 * d + m];
            md->frequency_hz = (60.0 + 37.0 * d) * (1.0 + m * split[d]);
            md->damping_ratio = zeta[d];
            strcpy(md->family, "same-direction");
            md->n = wn[d];
            for (size_t j = 0; j < NP; j++) {
                double x = wn[d] * (2 * M_PI * (double)j / NP - psi[d]);
                md->shape[j] = m ? sin(x) : cos(x);
            }
        }
    for (size_t k = 0; k < NM; k++) {
        const ema_mode *src = &a->modes[perm[k]];
        ema_mode *md = &b->modes[k];
        md->frequency_hz = src->frequency_hz;
        md->damping_ratio = src->damping_ratio;
        strcpy(md->family, src->family);
        md->n = src->n;
        double complex g = (0.7 + 0.1 * (double)k) * cexp(I * (0.4 * (double)k - 1.0));
        for (size_t j = 0; j < NP; j++) {
            size_t jr = (j + 7) % NP; /* B lists the DOFs starting at node 8 */
            b->dof_node[j] = a->dof_node[jr];
            md->shape[j] = g * src->shape[jr];
        }
    }
    /* resolved: n = 1 (3.5 % apart, half-power bandwidth 0.8 %) and n = 3 (1.2 %, 0.6 %); not
     * resolved: n = 2 (0.4 % apart within 4 %) and the degenerate n = 5 */
    int pa[NM];
    ema_mac_doublets(a, 0.002, pa);
    const int want_partner[NM] = {-1, -1, 3, 2, -1, -1, 7, 6};
    for (int k = 0; k < NM; k++)
        assert_int_equal(pa[k], want_partner[k]);
    ema_mac_result *r;
    ema_error err;
    assert_int_equal(ema_mac_compute(a, b, NULL, &r, &err), EMA_OK);
    assert_int_equal(r->n_pairs, NM);
    for (size_t p = 0; p < NM; p++) {
        const ema_mac_pair *q = &r->pairs[p];
        assert_int_equal(perm[q->b], q->a); /* each mode paired with its own copy */
        assert_close(q->mac, 1.0, 1e-12, 0);
        int d = (int)q->a / 2;
        assert_int_equal(q->doublet, d == 1 || d == 3);
    }
    /* across the members of one doublet: 0 when resolved (orthogonal patterns), 1 when not */
    for (size_t k = 0; k < NM; k++) {
        size_t i = perm[k], other = i ^ 1, d = i / 2;
        double across = r->mac[other + k * NM];
        assert_close(across, (d == 1 || d == 3) ? 1.0 : 0.0, 0, 1e-12);
    }
    ema_mac_result_free(r);
    ema_mode_set_free(a);
    ema_mode_set_free(b);
}

/* Model nodes at 5 degree steps with their own numbers, measured at 45 degree steps: matched by
 * part and angle; a DOF measured in the opposite sense is turned round. */
static void geometry_matching_and_parts(void **state)
{
    (void)state;
    enum { NM = 72, NS = 8 };
    ema_mode_set *model = new_set(2, 2 * NM), *meas = new_set(2, 2 * NS);
    ema_point mp[2 * NM], sp[2 * NS];
    for (int i = 0; i < NM; i++) {
        double th = 5.0 * i;
        for (int part = 0; part < 2; part++) {
            int j = i + part * NM;
            model->dof_node[j] = part ? 1001 + i : 1 + i;
            mp[j] = (ema_point){model->dof_node[j], "", "", th, 1};
            strcpy(mp[j].part, part ? "sidewall" : "tread");
            model->modes[0].shape[j] = cos(2 * th * M_PI / 180) * (part ? 0.8 : 1.0);
            model->modes[1].shape[j] = cos(2 * th * M_PI / 180) * (part ? -0.5 : 1.0);
        }
    }
    for (int i = 0; i < NS; i++) {
        double th = 45.0 * i + 1.0; /* 1 degree off the model grid */
        for (int part = 0; part < 2; part++) {
            int j = i + part * NS;
            meas->dof_node[j] = part ? 201 + i : 101 + i;
            sp[j] = (ema_point){meas->dof_node[j], "", "", th, 1};
            strcpy(sp[j].part, part ? "sidewall" : "tread");
            double th0 = 45.0 * i * M_PI / 180;
            meas->modes[0].shape[j] = cos(2 * th0) * (part ? 0.8 : 1.0);
            meas->modes[1].shape[j] = cos(2 * th0) * (part ? -0.5 : 1.0);
        }
    }
    meas->dof_dir[3] = -EMA_DIR_RADIAL;
    sp[3].direction = -EMA_DIR_RADIAL;
    meas->modes[0].shape[3] *= -1;
    meas->modes[1].shape[3] *= -1;
    assert_int_equal(ema_mode_set_set_points(model, mp, 2 * NM, NULL), EMA_OK);
    assert_int_equal(ema_mode_set_set_points(meas, sp, 2 * NS, NULL), EMA_OK);
    ema_mac_config cfg;
    ema_mac_config_default(&cfg);
    cfg.doublets = 0;
    ema_mac_result *r;
    ema_error err;
    assert_int_equal(ema_mac_compute(meas, model, &cfg, &r, &err), EMA_OK);
    assert_int_equal(r->match, EMA_MAC_MATCH_GEOMETRY);
    assert_int_equal(r->n_dof, 2 * NS);
    assert_int_equal(r->dof_node_b[1], 1 + 9);
    assert_int_equal(r->dof_node_b[NS + 1], 1001 + 9);
    assert_close(r->mac[0], 1.0, 1e-12, 0);
    assert_close(r->mac[3], 1.0, 1e-12, 0);
    /* tread + sidewall: (1 + 0.8 * -0.5)^2 / ((1 + 0.64)(1 + 0.25)) */
    double want = pow(1 - 0.4, 2) / (1.64 * 1.25);
    assert_close(r->mac[2], want, 1e-12, 0);
    ema_mac_result_free(r);
    /* tread only: the two families have the same tread pattern. */
    cfg.parts = "tread";
    assert_int_equal(ema_mac_compute(meas, model, &cfg, &r, &err), EMA_OK);
    assert_int_equal(r->n_dof, NS);
    assert_close(r->mac[2], 1.0, 1e-12, 0);
    ema_mac_result_free(r);
    /* Node matching finds nothing in common. */
    cfg.parts = NULL;
    cfg.match = EMA_MAC_MATCH_NODE;
    assert_int_equal(ema_mac_compute(meas, model, &cfg, &r, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "no DOFs in common (matched by node number"));
    assert_null(r);
    /* A tolerance smaller than the offset finds nothing either. */
    cfg.match = EMA_MAC_MATCH_GEOMETRY;
    cfg.angle_tol_deg = 0.5;
    assert_int_equal(ema_mac_compute(meas, model, &cfg, &r, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "angle within 0.5 deg"));
    cfg.angle_tol_deg = 5;
    cfg.parts = "rim";
    assert_int_equal(ema_mac_compute(meas, model, &cfg, &r, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "parts rim"));
    ema_mode_set_free(model);
    ema_mode_set_free(meas);
}

static void bad_input(void **state)
{
    (void)state;
    ema_mode_set *a = new_set(2, 3), *e;
    a->modes[0].shape[0] = 1;
    a->modes[1].shape[1] = 1;
    assert_int_equal(ema_mode_set_alloc(&e, 0, 3, NULL), EMA_OK);
    ema_mac_result *r;
    ema_error err;
    assert_int_equal(ema_mac_compute(e, a, NULL, &r, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "mode set A has no modes"));
    assert_int_equal(ema_mac_compute(a, e, NULL, &r, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "mode set B has no modes"));
    ema_mac_config cfg;
    ema_mac_config_default(&cfg);
    cfg.parts = "tread";
    assert_int_equal(ema_mac_compute(a, a, &cfg, &r, &err), EMA_EINVAL);
    assert_non_null(strstr(err.detail, "no points table"));
    ema_mac_config_default(&cfg);
    cfg.threshold = 1.5;
    assert_int_equal(ema_mac_compute(a, a, &cfg, &r, &err), EMA_EINVAL);
    /* One common DOF only. */
    ema_mode_set *b = new_set(2, 3);
    b->dof_node[1] = 11;
    b->dof_node[2] = 12;
    assert_int_equal(ema_mac_compute(a, b, NULL, &r, &err), EMA_ENODATA);
    assert_non_null(strstr(err.detail, "only 1 DOF in common"));
    /* A zero shape gives NaN, not a pair score. */
    b->dof_node[1] = 2;
    b->dof_node[2] = 3;
    b->modes[0].shape[0] = 1;
    assert_int_equal(ema_mac_compute(a, b, NULL, &r, &err), EMA_OK);
    assert_true(isnan(r->mac[0 + 1 * 2]));
    ema_mac_result_free(r);
    /* A file of another format is refused by the reader. */
    char dir[256], path[512];
    assert_non_null(ema_test_tmpdir(dir, sizeof dir));
    snprintf(path, sizeof path, "%s/t.json", dir);
    FILE *fp = fopen(path, "w");
    fputs("{\"format\": \"ema-tire-1\", \"belt_radius_m\": 0.6}", fp);
    fclose(fp);
    ema_mode_set *t;
    assert_int_equal(ema_modes_read(path, &t, &err), EMA_EFORMAT);
    assert_non_null(strstr(err.detail, "expected \"ema-modes-1\""));
    unlink(path);
    rmdir(dir);
    ema_mode_set_free(a);
    ema_mode_set_free(b);
    ema_mode_set_free(e);
}

/* The tire model: with tread DOFs only the two families of one wavenumber have the same tread
 * pattern (MAC 1); tread + sidewall separate them, to the value the closed-form sidewall-to-tread
 * ratios of the FD model give: (1 + r1 r2)^2 / ((1 + r1^2)(1 + r2^2)). */
static void tire_families(void **state)
{
    (void)state;
    ema_tire_params p;
    ema_tire_params_default(&p);
    enum { NSEG = 32, NMAX = 4 };
    ema_mode_set *s;
    ema_error err;
    if (ema_tire_modes(&p, NSEG, EMA_TIRE_SOLVER_DFT, NMAX, &s, &err) != EMA_OK) {
        print_error("%s\n", err.detail);
        fail();
    }
    ema_mac_config cfg;
    ema_mac_config_default(&cfg);
    for (int n = 1; n <= NMAX; n++) {
        /* The cos mode of each family (the first listed). */
        long same = -1, opp = -1;
        for (size_t k = 0; k < s->n_modes; k++) {
            if (s->modes[k].n != n)
                continue;
            if (same < 0 && strcmp(s->modes[k].family, "same-direction") == 0)
                same = (long)k;
            if (opp < 0 && strcmp(s->modes[k].family, "opposite-direction") == 0)
                opp = (long)k;
        }
        assert_true(same >= 0 && opp >= 0);
        double f[2], ratio[2];
        assert_int_equal(ema_tire_fd_harmonic(&p, NSEG, n, f, ratio, NULL), EMA_OK);
        double want = pow(1 + ratio[0] * ratio[1], 2) / ((1 + ratio[0] * ratio[0]) *
                                                         (1 + ratio[1] * ratio[1]));
        ema_mac_result *r;
        cfg.parts = "tread,rim";
        assert_int_equal(ema_mac_compute(s, NULL, &cfg, &r, &err), EMA_OK);
        assert_int_equal(r->n_dof, NSEG);
        assert_close(r->mac[same + opp * (long)r->n_a], 1.0, 1e-9, 0);
        ema_mac_result_free(r);
        cfg.parts = "tread,sidewall,rim";
        assert_int_equal(ema_mac_compute(s, NULL, &cfg, &r, &err), EMA_OK);
        assert_int_equal(r->n_dof, 2 * NSEG);
        double got = r->mac[same + opp * (long)r->n_a];
        assert_close(got, want, 1e-9, 1e-12);
        assert_true(got < 0.5);
        ema_mac_result_free(r);
    }
    ema_mode_set_free(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(orthogonal_shapes_give_identity),
        cmocka_unit_test(scaled_rotated_copies_give_one),
        cmocka_unit_test(known_angle_gives_cos_squared),
        cmocka_unit_test(hungarian_matches_brute_force),
        cmocka_unit_test(permuted_sets_are_paired_back),
        cmocka_unit_test(doublet_subspace),
        cmocka_unit_test(split_doublets_pair_one_by_one),
        cmocka_unit_test(geometry_matching_and_parts),
        cmocka_unit_test(bad_input),
        cmocka_unit_test(tire_families),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
