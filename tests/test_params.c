/* test_params.c — job validation: every bad body refused with the field named, defaults filled,
 * canonical form stable and exact. Cases are rows of a table. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "params.h"
#include "testlib.h"

typedef struct {
    const char *body;
    rg_status code;    /* expected status */
    const char *field; /* expected field named (for failures) */
} param_case;

static const param_case cases[] = {
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0}", RG_OK, ""},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1e5}", RG_OK, ""},
    {"{\"kind\":\"dsmc\",\"alpha\":1,\"beta\":-1,\"average_from\":\"auto\"}", RG_OK, ""},
    {"[1,2]", RG_EINVAL, ""},
    {"{\"alpha\":0.9,\"beta\":0}", RG_EINVAL, "kind"},
    {"{\"kind\":\"lbm\",\"alpha\":0.9,\"beta\":0}", RG_EINVAL, "kind"},
    {"{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0}", RG_OK, ""},
    {"{\"kind\":\"md\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0.31}", RG_EINVAL,
     "packing_fraction"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"packing_fraction\":0.1}", RG_EINVAL,
     "packing_fraction"},
    {"{\"kind\":3,\"alpha\":0.9,\"beta\":0}", RG_EINVAL, "kind"},
    {"{\"kind\":\"theory\",\"beta\":0}", RG_EINVAL, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":1.5,\"beta\":0}", RG_EINVAL, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":-0.1,\"beta\":0}", RG_EINVAL, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":\"0.9\",\"beta\":0}", RG_EINVAL, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":true,\"beta\":0}", RG_EINVAL, "alpha"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":1.01}", RG_EINVAL, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":null}", RG_EINVAL, "beta"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0}", RG_EINVAL, "kappa"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"kappa\":0.7}", RG_EINVAL, "kappa"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"kappa\":1e-308}", RG_EINVAL, "kappa"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"collisions\":5e-324}", RG_EINVAL,
     "collisions"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":2,\"replicas\":256,"
     "\"samples\":10000,\"collisions\":1}", RG_OK, ""},
    /* 1.5e6 x 100 particles (57 bytes each) fit the 8 GiB cap alone; the 100 x 10^4 recorded
     * samples do not. */
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1500000,\"replicas\":100,"
     "\"samples\":10000,\"collisions\":1}", RG_ETOOBIG, "particles"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"theta0\":0}", RG_EINVAL, "theta0"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"collisions\":-1}", RG_EINVAL, "collisions"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"samples\":1}", RG_EINVAL, "samples"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"samples\":2.5}", RG_EINVAL, "samples"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"spacing\":\"cubic\"}", RG_EINVAL, "spacing"},
    {"{\"kind\":\"theory\",\"aplha\":0.9,\"beta\":0}", RG_EINVAL, "aplha"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"particles\":100}", RG_EINVAL, "particles"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1}", RG_EINVAL, "particles"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":1e12}", RG_ETOOBIG, "particles"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":0}", RG_EINVAL, "replicas"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"replicas\":100000}", RG_ETOOBIG, "replicas"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"seed\":-3}", RG_EINVAL, "seed"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"threads\":-1}", RG_EINVAL, "threads"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"collisions\":1e9}", RG_ETOOBIG, "collisions"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"particles\":10000000,\"replicas\":100}",
     RG_ETOOBIG, "particles"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"average_from\":500}", RG_EINVAL,
     "average_from"},
    {"{\"kind\":\"dsmc\",\"alpha\":0.9,\"beta\":0,\"average_from\":\"later\"}", RG_EINVAL,
     "average_from"},
    {"{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":0,\"alpha\":0.8}", RG_EINVAL, ""},
    {"{\"kind\":\"theory\",\"alpha\":1e400,\"beta\":0}", RG_EINVAL, ""},
    {"{\"kind\":\"theory\",\"alpha\":NaN,\"beta\":0}", RG_EINVAL, ""},
    {"{\"kind\":\"theory\",\"alpha\":0.9,", RG_EINVAL, ""},
};

int main(void)
{
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const param_case *c = &cases[i];
        rg_params p;
        rg_error err;
        rg_error_clear(&err);
        rg_status s = rg_params_from_text(c->body, strlen(c->body), NULL, &p, &err);
        CHECK(s == c->code, "%s: status %d, expected %d (%s)", c->body, s, c->code, err.message);
        if (c->code != RG_OK)
            CHECK(strcmp(err.field, c->field) == 0 && err.message[0] != '\0',
                  "%s: field \"%s\", expected \"%s\"", c->body, err.field, c->field);
    }

    /* Defaults are filled, and the canonical form parses back to the same parameters. */
    const char *body = "{\"kind\":\"dsmc\",\"beta\":-0.575,\"alpha\":0.7,\"threads\":2}";
    rg_params p, q;
    rg_error err;
    CHECK(rg_params_from_text(body, strlen(body), NULL, &p, &err) == RG_OK, "parse");
    CHECK(p.kappa == 0.4 && p.theta0 == 1.0 && p.particles == 100000 && p.replicas == 4 &&
              p.average_from < 0,
          "defaults filled");
    char *canon = rg_params_canonical(&p);
    CHECK(canon && strstr(canon, "\"alpha\":0.7,") && strstr(canon, "\"beta\":-0.575,") &&
              !strstr(canon, "threads"),
          "canonical form: %s", canon ? canon : "(null)");
    CHECK(rg_params_from_text(canon, strlen(canon), NULL, &q, &err) == RG_OK, "reparse canonical");
    q.threads = p.threads;
    CHECK(memcmp(&p, &q, sizeof p) == 0, "canonical form round-trips bit for bit");
    /* The same job written differently has the same key; threads does not enter it. */
    const char *body2 = "{\"alpha\":0.70,\"kind\":\"dsmc\",\"beta\":-5.75e-1,\"kappa\":0.4}";
    CHECK(rg_params_from_text(body2, strlen(body2), NULL, &q, &err) == RG_OK, "parse 2");
    char *canon2 = rg_params_canonical(&q);
    CHECK(canon2 && strcmp(canon, canon2) == 0, "same key: %s vs %s", canon, canon2);
    free(canon);
    free(canon2);
    /* -0 and 0 are one value and one key. */
    const char *bz = "{\"kind\":\"theory\",\"alpha\":0.9,\"beta\":-0.0}";
    CHECK(rg_params_from_text(bz, strlen(bz), NULL, &q, &err) == RG_OK, "parse -0");
    char *cz = rg_params_canonical(&q);
    CHECK(cz && strstr(cz, "\"beta\":0,") != NULL, "beta -0 canonical: %s", cz ? cz : "(null)");
    free(cz);

    /* A message that echoes user input stays valid UTF-8, even cut at its length limit. */
    {
        char body[2048] = "{\"kind\":\"";
        for (int i = 0; i < 300; i++)
            strcat(body, "\xc3\xa9"); /* é */
        strcat(body, "\",\"alpha\":0.9,\"beta\":0}");
        rg_status s = rg_params_from_text(body, strlen(body), NULL, &q, &err);
        json_t *m = json_string(err.message);
        CHECK(s == RG_EINVAL && m != NULL, "truncated message is valid UTF-8");
        json_decref(m);
        char bad[] = "a\xff\xfe b \xc3\xa9 \xe2\x82";
        rg_utf8_sanitize(bad);
        CHECK(strcmp(bad, "a?? b \xc3\xa9 ") == 0, "sanitize: %s", bad);
    }

    /* Shortest round-trip formatting. */
    const double xs[] = {0.9, 0.1 + 0.2, 1.0 / 3.0, 1e-300, 2.0 / 3.0, 123456789.0, -0.575};
    for (size_t i = 0; i < sizeof xs / sizeof xs[0]; i++) {
        char buf[40];
        rg_format_double(xs[i], buf, sizeof buf);
        CHECK(strtod(buf, NULL) == xs[i], "round trip %s", buf);
    }
    char buf[40];
    rg_format_double(0.9, buf, sizeof buf);
    CHECK(strcmp(buf, "0.9") == 0, "0.9 printed as %s", buf);

    /* Grid: starts at 0, increasing, ends exactly at N_max. */
    p.samples = 50;
    p.collisions = 300;
    double N[50];
    rg_grid_fill(&p, N);
    int inc = 1;
    for (int i = 1; i < 50; i++)
        inc &= N[i] > N[i - 1];
    CHECK(N[0] == 0.0 && N[49] == 300.0 && inc && fabs(N[1] - 0.01) < 1e-15, "log grid");
    p.spacing = RG_SPACING_LINEAR;
    rg_grid_fill(&p, N);
    CHECK(N[0] == 0.0 && N[49] == 300.0 && fabs(N[1] - 300.0 / 49) < 1e-12, "linear grid");
    return rg_test_done();
}
