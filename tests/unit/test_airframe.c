/* test_airframe.c — loading airframes: built-ins from anywhere, paths, round trips, and
 * one clear line for each kind of bad file. */
#include "check.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "airframe.h"

static char dir[] = "/tmp/hb-airframe-XXXXXX";

static void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    if (f) {
        fputs(text, f);
        fclose(f);
    }
}

/* x525 as JSON, changed by `edit`, written to dir/NAME.json; returns the load's rc. */
static int load_edited(const char *name, void (*edit)(json_t *), char *err, size_t errlen)
{
    airframe_t af;
    char e[256];
    airframe_load("x525", &af, e, sizeof e);
    char *text = airframe_to_json(&af);
    json_t *root = json_loads(text, 0, NULL);
    free(text);
    edit(root);
    char path[128];
    snprintf(path, sizeof path, "%s/%s.json", dir, name);
    json_dump_file(root, path, JSON_INDENT(1));
    json_decref(root);
    return airframe_load(path, &af, err, errlen);
}

static void del_mass(json_t *r) { json_object_del(r, "mass_kg"); }
static void str_mass(json_t *r) { json_object_set_new(json_object_get(r, "mass_kg"), "value", json_string("heavy")); }
static void neg_mass(json_t *r) { json_object_set_new(json_object_get(r, "mass_kg"), "value", json_real(-1.0)); }
static void bare_mass(json_t *r) { json_object_set_new(r, "mass_kg", json_real(1.4)); }
static void no_source(json_t *r) { json_object_del(json_object_get(r, "k_thrust"), "source"); }
static void bad_spin(json_t *r) { json_object_set_new(json_array_get(json_object_get(r, "motors"), 2), "spin", json_string("up")); }
static void three_motors(json_t *r) { json_array_remove(json_object_get(r, "motors"), 3); }
static void esc_swapped(json_t *r) { json_object_set_new(json_object_get(r, "esc_max_us"), "value", json_real(1000.0)); }
static void nan_ground(json_t *r) { json_object_set_new(json_object_get(r, "ground"), "value", json_integer(1)); }
static void motor_far(json_t *r) { json_object_set_new(json_object_get(json_array_get(json_object_get(r, "motors"), 0), "x_m"), "value", json_real(50.0)); }
static void renamed(json_t *r) { json_object_set_new(r, "name", json_string("x525-heavy")); json_object_set_new(json_object_get(r, "mass_kg"), "value", json_real(2.0)); }

static void expect_error(const char *what, int rc, const char *err, const char *needle)
{
    CHECK(rc == -1, "%s: rejected", what);
    CHECK(strstr(err, needle) != NULL, "%s: message '%s' mentions '%s'", what, err, needle);
    CHECK(strchr(err, '\n') == NULL, "%s: one line", what);
}

static void test_builtins(void)
{
    char err[256];
    airframe_t a, b;
    int n = 0;
    for (const char *const *name = airframe_builtin_names; *name; name++, n++) {
        CHECK(airframe_load(*name, &a, err, sizeof err) == 0, "built-in %s loads: %s", *name, err);
        CHECK(strcmp(a.name, *name) == 0, "built-in %s names itself", *name);
        for (int i = 0; i < AIRFRAME_NFIELDS; i++)
            CHECK(a.source[i][0] != '\0', "%s: field %d has a source", *name, i);
        for (int i = 0; i < AIRFRAME_MOTORS; i++)
            CHECK(a.motor[i].source[0] && a.motor[i].position[0], "%s: motor %d sourced and labelled", *name, i + 1);
    }
    CHECK(n == 2, "two built-ins");
    /* from another working directory */
    char cwd[4096];
    CHECK(getcwd(cwd, sizeof cwd) != NULL, "getcwd");
    CHECK(chdir("/") == 0, "chdir /");
    CHECK(airframe_load("x525", &a, err, sizeof err) == 0, "x525 loads from / (%s)", err);
    CHECK(chdir(cwd) == 0, "chdir back");
    CHECK(a.mass_kg == 1.3983 && a.ground, "x525 values");
    /* round trip through JSON text and a path */
    char *text = airframe_to_json(&a);
    CHECK(text != NULL, "to_json");
    char path[128];
    snprintf(path, sizeof path, "%s/copy.json", dir);
    write_text(path, text);
    CHECK(airframe_load(path, &b, err, sizeof err) == 0, "its JSON loads as a path: %s", err);
    char *text2 = airframe_to_json(&b);
    CHECK(text2 && strcmp(text, text2) == 0, "round trip is exact");
    CHECK(b.k_thrust == a.k_thrust && b.motor[3].y_m == a.motor[3].y_m && b.motor[2].spin == -1,
          "round trip values");
    CHECK(strstr(text, "\"source\"") && strstr(text, "Table 1"), "to_json keeps the sources");
    free(text);
    free(text2);
    CHECK(load_edited("heavy", renamed, err, sizeof err) == 0, "an edited copy loads: %s", err);
}

static void test_errors(void)
{
    char err[256], path[128];
    airframe_t af;
    expect_error("unknown name", airframe_load("x999", &af, err, sizeof err), err, "unknown airframe 'x999'");
    snprintf(path, sizeof path, "%s/missing.json", dir);
    expect_error("missing file", airframe_load(path, &af, err, sizeof err), err, "No such file");
    snprintf(path, sizeof path, "%s/bad.json", dir);
    write_text(path, "{\"name\": \"bad\",\n \"mass_kg\": {\"value\": 1.0,, }\n");
    expect_error("bad JSON", airframe_load(path, &af, err, sizeof err), err, "bad JSON at line 2");
    snprintf(path, sizeof path, "%s/array.json", dir);
    write_text(path, "[1, 2]");
    expect_error("not an object", airframe_load(path, &af, err, sizeof err), err, "not a JSON object");
    expect_error("missing field", load_edited("nomass", del_mass, err, sizeof err), err, "missing field 'mass_kg'");
    expect_error("non-numeric", load_edited("strmass", str_mass, err, sizeof err), err, "'mass_kg' value is not a number");
    expect_error("out of range", load_edited("negmass", neg_mass, err, sizeof err), err, "mass_kg = -1 out of range");
    expect_error("bare number", load_edited("baremass", bare_mass, err, sizeof err), err, "\"source\"");
    expect_error("no source", load_edited("nosource", no_source, err, sizeof err), err, "'k_thrust' has no source");
    expect_error("bad spin", load_edited("badspin", bad_spin, err, sizeof err), err, "motors[2].spin");
    expect_error("three motors", load_edited("three", three_motors, err, sizeof err), err, "array of 4 motors");
    expect_error("ESC range", load_edited("esc", esc_swapped, err, sizeof err), err, "esc_max_us (1000) must exceed");
    expect_error("ground not bool", load_edited("ground", nan_ground, err, sizeof err), err, "'ground' value must be true or false");
    expect_error("motor far away", load_edited("far", motor_far, err, sizeof err), err, "motors[0] position");
    CHECK(strstr(err, dir) != NULL, "the message names the file: %s", err);
    expect_error("empty", airframe_load("", &af, err, sizeof err), err, "empty");
}

int main(void)
{
    if (!mkdtemp(dir)) {
        printf("FAIL mkdtemp\n");
        return 1;
    }
    test_builtins();
    test_errors();
    char cmd[160];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) printf("note: could not remove %s\n", dir);
    return check_summary();
}
