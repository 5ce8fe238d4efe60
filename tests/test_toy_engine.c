/* test_toy_engine.c — a new engine is its own files plus one row of the engine table: the core
 * is built once more with the toy engine's row (tests/toy_engine.h, under the compile
 * definitions RG_EXTRA_KIND and RG_EXTRA_ENGINE_H that CMakeLists.txt sets for this test only),
 * and a toy job goes through the parameter validation, the cache key, the cost and memory
 * estimates and rg_job_run end to end, with the shared simulation runner and document. */
#include <math.h>
#include <string.h>

#include "engine.h"
#include "job.h"
#include "params.h"
#include "testlib.h"
#include "toy_engine.h"

static double num(const json_t *o, const char *a, const char *b)
{
    const json_t *v = json_object_get(o, a);
    return json_number_value(b ? json_object_get(v, b) : v);
}

static void validation(void)
{
    char kinds[128];
    rg_kind_list(kinds, sizeof kinds);
    CHECK(strstr(kinds, "\"toy\"") != NULL, "the kinds name the toy: %s", kinds);
    CHECK(rg_kind_from_name("toy") == RG_KIND_TOY && strcmp(rg_kind_name(RG_KIND_TOY), "toy") == 0,
          "the toy's name and kind");
    CHECK(strcmp(rg_engine_version(RG_KIND_TOY), "toy-1") == 0, "its version");

    rg_params p;
    rg_error err;
    const char *ok = "{\"kind\":\"toy\",\"alpha\":0.8,\"beta\":0}";
    CHECK(rg_params_from_text(ok, strlen(ok), NULL, &p, &err) == RG_OK, "a toy job parses: %s",
          err.message);
    CHECK(p.kind == RG_KIND_TOY && p.particles == 64 && p.replicas == 2 && p.samples == 11 &&
              p.collisions == 10.0 && p.spacing == RG_SPACING_LINEAR && p.average_from < 0,
          "with the toy row's defaults (%lld particles, %d replicas)", (long long)p.particles,
          p.replicas);
    char *key = rg_params_canonical(&p);
    CHECK(key && strstr(key, "\"kind\":\"toy\"") && strstr(key, "\"particles\":64") &&
              !strstr(key, "packing_fraction"),
          "its cache key: %s", key ? key : "(null)");
    free(key);
    CHECK(rg_engine_cost_seconds(&p) > 0.01 &&
              rg_params_memory_bytes(&p) == 2.0 * (64 * 16.0 + 11 * RG_DSMC_BYTES_PER_SAMPLE),
          "its cost and memory from the row (%g s, %g bytes)", rg_engine_cost_seconds(&p),
          rg_params_memory_bytes(&p));

    const char *md_field = "{\"kind\":\"toy\",\"alpha\":0.8,\"beta\":0,\"packing_fraction\":0.1}";
    CHECK(rg_params_from_text(md_field, strlen(md_field), NULL, &p, &err) == RG_EINVAL &&
              strcmp(err.field, "packing_fraction") == 0,
          "a field its row does not list is refused, naming it (%s)", err.message);
    const char *range = "{\"kind\":\"toy\",\"alpha\":1.5,\"beta\":0}";
    CHECK(rg_params_from_text(range, strlen(range), NULL, &p, &err) == RG_EINVAL &&
              strcmp(err.field, "alpha") == 0,
          "the table's range applies to the toy (%s)", err.message);
    const char *big = "{\"kind\":\"toy\",\"alpha\":0.8,\"beta\":0,\"collisions\":1e7}";
    CHECK(rg_params_from_text(big, strlen(big), NULL, &p, &err) == RG_ETOOBIG &&
              strcmp(err.field, "collisions") == 0,
          "and the table's cap (%s)", err.message);
}

static void run(void)
{
    json_t *doc = rg_test_run_job("{\"kind\":\"toy\",\"alpha\":0.8,\"beta\":0,\"theta0\":2,"
                                  "\"threads\":2}");
    if (!CHECK(doc != NULL, "a toy job runs"))
        return;
    const char *kind = json_string_value(json_object_get(doc, "kind"));
    CHECK(kind && strcmp(kind, "toy") == 0 &&
              strcmp(json_string_value(json_object_get(doc, "engine_version")), "toy-1") == 0,
          "its document names the toy and its version");
    double eps = (1.0 - 0.8 * 0.8) / 3.0;
    const json_t *curves = json_object_get(doc, "curves");
    const json_t *T = json_object_get(curves, "T_t"), *lnT = json_object_get(curves, "ln_T_t");
    size_t n = json_array_size(T);
    CHECK(n == 11 && json_array_size(lnT) == 11, "the curves have the grid's 11 points (%zu)", n);
    CHECK_NEAR(json_number_value(json_array_get(T, n - 1)), exp(-eps * 10.0), 1e-12,
               "T_t at N = 10 is Haff's");
    CHECK_NEAR(json_number_value(json_array_get(lnT, n - 1)), -eps * 10.0, 1e-12, "ln T_t too");
    CHECK_NEAR(num(doc, "stationary", "theta"), 2.0, 1e-12, "the stationary theta is theta0");
    CHECK_NEAR(num(doc, "stationary", "a20"), 0.0, 1e-12, "and a20 is 0");
    CHECK(json_object_get(curves, "acceptance") == NULL &&
              json_object_get(curves, "flow_energy_excess") == NULL &&
              json_object_get(doc, "moments") != NULL,
          "only the quantities its row names are curves");
    CHECK(json_object_get(json_object_get(doc, "moments"), "curves") != NULL &&
              json_object_size(json_object_get(json_object_get(doc, "moments"), "curves")) == 0,
          "no moment curves: its row gives none");
    CHECK_NEAR(num(doc, "toy", "haff_rate"), eps, 1e-15, "its own key, from its own file");
    CHECK(num(doc, "collisions", NULL) == 2.0 * 64 * 10, /* replicas x particles x N */
          "the runner counted its collisions (%g)", num(doc, "collisions", NULL));
    json_decref(doc);
}

int main(void)
{
    validation();
    run();
    return rg_test_done();
}
