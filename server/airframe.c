/* airframe.c — loading airframes from JSON, writing them back, and the ESC curve.
 *
 * The built-in airframe files are assembled into this object (.incbin, paths relative
 * to the repository root where make runs), so `paper` and `x525` load from any working
 * directory; mk/plant.mk makes this object depend on them. Every number in a file is
 * {"value": N, "source": "..."}; both halves are kept so that provenance and
 * `hilbench airframe show` say where each number came from. Errors are one line that
 * names the file and the field. */
#include "airframe.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <jansson.h>

/* The files themselves, NUL-terminated. */
__asm__(".section .rodata\n"
        ".global hb_airframe_paper_json\n"
        ".hidden hb_airframe_paper_json\n"
        "hb_airframe_paper_json:\n"
        ".incbin \"airframes/paper.json\"\n"
        ".byte 0\n"
        ".global hb_airframe_x525_json\n"
        ".hidden hb_airframe_x525_json\n"
        "hb_airframe_x525_json:\n"
        ".incbin \"airframes/x525.json\"\n"
        ".byte 0\n"
        ".previous\n");
extern const char hb_airframe_paper_json[];
extern const char hb_airframe_x525_json[];

const char *const airframe_builtin_names[] = {"paper", "x525", NULL};

static const char *builtin_text(const char *name)
{
    if (strcmp(name, "paper") == 0) return hb_airframe_paper_json;
    if (strcmp(name, "x525") == 0) return hb_airframe_x525_json;
    return NULL;
}

typedef struct scalar_desc {
    const char *name;
    size_t offset;
    double lo, hi;
} scalar_desc_t;

static const scalar_desc_t scalars[] = {
#define AIRFRAME_DESC_(n, lo, hi) {#n, offsetof(airframe_t, n), (lo), (hi)},
    AIRFRAME_SCALARS(AIRFRAME_DESC_)
#undef AIRFRAME_DESC_
};
#define NSCALARS (sizeof scalars / sizeof scalars[0])

static int fail(char *err, size_t errlen, const char *fmt, ...)
{
    if (err && errlen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return -1;
}

/* Copies at most dst_len-1 bytes; a longer text is an error, not a silent cut. */
static int copy_str(char *dst, size_t dst_len, const char *src)
{
    size_t n = strlen(src);
    if (n >= dst_len) return -1;
    memcpy(dst, src, n + 1);
    return 0;
}

/* {"value": number|bool, "source": "..."} under key in obj. want_bool picks the type. */
static int read_sourced(json_t *obj, const char *key, const char *where, const char *origin,
                        bool want_bool, double *value, bool *flag, char *src, char *err,
                        size_t errlen)
{
    json_t *f = json_object_get(obj, key);
    if (!f) return fail(err, errlen, "airframe %s: missing field '%s%s'", origin, where, key);
    if (!json_is_object(f))
        return fail(err, errlen, "airframe %s: field '%s%s' must be {\"value\": ..., \"source\": \"...\"}",
                    origin, where, key);
    json_t *v = json_object_get(f, "value");
    json_t *s = json_object_get(f, "source");
    if (!v) return fail(err, errlen, "airframe %s: field '%s%s' has no value", origin, where, key);
    if (want_bool) {
        if (!json_is_boolean(v))
            return fail(err, errlen, "airframe %s: field '%s%s' value must be true or false",
                        origin, where, key);
        *flag = json_is_true(v);
    } else {
        if (!json_is_number(v))
            return fail(err, errlen, "airframe %s: field '%s%s' value is not a number", origin,
                        where, key);
        *value = json_number_value(v);
    }
    if (!json_is_string(s) || json_string_length(s) == 0)
        return fail(err, errlen, "airframe %s: field '%s%s' has no source (a non-empty string)",
                    origin, where, key);
    if (copy_str(src, AIRFRAME_SOURCE_LEN, json_string_value(s)) != 0)
        return fail(err, errlen, "airframe %s: field '%s%s' source longer than %d characters",
                    origin, where, key, AIRFRAME_SOURCE_LEN - 1);
    return 0;
}

static int read_motor(json_t *m, int i, const char *origin, airframe_motor_t *out, char *err,
                      size_t errlen)
{
    char where[32];
    snprintf(where, sizeof where, "motors[%d].", i);
    if (!json_is_object(m))
        return fail(err, errlen, "airframe %s: motors[%d] must be an object", origin, i);
    json_t *pos = json_object_get(m, "position");
    if (!json_is_string(pos) || json_string_length(pos) == 0 ||
        copy_str(out->position, sizeof out->position, json_string_value(pos)) != 0)
        return fail(err, errlen, "airframe %s: motors[%d].position must be a label of 1-%zu characters",
                    origin, i, sizeof out->position - 1);
    json_t *spin = json_object_get(m, "spin");
    const char *sp = json_is_string(spin) ? json_string_value(spin) : "";
    if (strcmp(sp, "ccw") == 0) out->spin = 1;
    else if (strcmp(sp, "cw") == 0) out->spin = -1;
    else return fail(err, errlen, "airframe %s: motors[%d].spin must be \"ccw\" or \"cw\"", origin, i);
    char ysrc[AIRFRAME_SOURCE_LEN];
    if (read_sourced(m, "x_m", where, origin, false, &out->x_m, NULL, out->source, err, errlen) ||
        read_sourced(m, "y_m", where, origin, false, &out->y_m, NULL, ysrc, err, errlen))
        return -1;
    if (!(fabs(out->x_m) <= 10.0) || !(fabs(out->y_m) <= 10.0))
        return fail(err, errlen, "airframe %s: motors[%d] position (%g, %g) m out of range [-10, 10]",
                    origin, i, out->x_m, out->y_m);
    return 0;
}

static int check_consistency(const airframe_t *af, const char *origin, char *err, size_t errlen)
{
    if (!(af->esc_max_us > af->esc_min_us))
        return fail(err, errlen, "airframe %s: esc_max_us (%g) must exceed esc_min_us (%g)",
                    origin, af->esc_max_us, af->esc_min_us);
    if (!(af->rotor_max_rads >= af->rotor_min_rads))
        return fail(err, errlen, "airframe %s: rotor_max_rads (%g) below rotor_min_rads (%g)",
                    origin, af->rotor_max_rads, af->rotor_min_rads);
    if (!(af->esc_max_rads >= af->esc_idle_rads))
        return fail(err, errlen, "airframe %s: esc_max_rads (%g) below esc_idle_rads (%g)",
                    origin, af->esc_max_rads, af->esc_idle_rads);
    return 0;
}

static int parse_root(json_t *root, const char *origin, airframe_t *af, char *err, size_t errlen)
{
    if (!json_is_object(root)) return fail(err, errlen, "airframe %s: not a JSON object", origin);
    memset(af, 0, sizeof *af);
    json_t *name = json_object_get(root, "name");
    if (!json_is_string(name) || json_string_length(name) == 0 ||
        copy_str(af->name, sizeof af->name, json_string_value(name)) != 0)
        return fail(err, errlen, "airframe %s: 'name' must be a string of 1-%zu characters",
                    origin, sizeof af->name - 1);
    json_t *desc = json_object_get(root, "description");
    if (desc && (!json_is_string(desc) ||
                 copy_str(af->description, sizeof af->description, json_string_value(desc)) != 0))
        return fail(err, errlen, "airframe %s: 'description' must be a string under %zu characters",
                    origin, sizeof af->description);
    for (size_t i = 0; i < NSCALARS; i++) {
        const scalar_desc_t *d = &scalars[i];
        double *v = (double *)((char *)af + d->offset);
        if (read_sourced(root, d->name, "", origin, false, v, NULL, af->source[i], err, errlen))
            return -1;
        if (!(*v >= d->lo && *v <= d->hi))
            return fail(err, errlen, "airframe %s: %s = %g out of range [%g, %g]", origin, d->name,
                        *v, d->lo, d->hi);
    }
    double unused;
    if (read_sourced(root, "ground", "", origin, true, &unused, &af->ground,
                     af->source[AIRFRAME_F_ground], err, errlen))
        return -1;
    json_t *motors = json_object_get(root, "motors");
    if (!json_is_array(motors) || json_array_size(motors) != AIRFRAME_MOTORS)
        return fail(err, errlen, "airframe %s: 'motors' must be an array of %d motors", origin,
                    AIRFRAME_MOTORS);
    for (int i = 0; i < AIRFRAME_MOTORS; i++)
        if (read_motor(json_array_get(motors, (size_t)i), i, origin, &af->motor[i], err, errlen))
            return -1;
    return check_consistency(af, origin, err, errlen);
}

int airframe_parse(const char *json_text, const char *origin, airframe_t *af, char *err,
                   size_t errlen)
{
    json_error_t je;
    json_t *root = json_loads(json_text, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        return fail(err, errlen, "airframe %s: bad JSON at line %d column %d: %s", origin,
                    je.line, je.column, je.text);
    int rc = parse_root(root, origin, af, err, errlen);
    json_decref(root);
    return rc;
}

static bool is_path(const char *s)
{
    size_t n = strlen(s);
    return strchr(s, '/') != NULL || (n >= 5 && strcmp(s + n - 5, ".json") == 0);
}

static char *read_file(const char *path, char *err, size_t errlen)
{
    /* O_NONBLOCK and a regular file only: a FIFO or a device would block the caller */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC);
    struct stat st;
    if (fd < 0 || fstat(fd, &st) != 0) {
        fail(err, errlen, "airframe file '%s': %s", path, strerror(errno));
        if (fd >= 0)
            close(fd);
        return NULL;
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        fail(err, errlen, "airframe file '%s': not a regular file", path);
        return NULL;
    }
    FILE *f = fdopen(fd, "rb");
    if (!f) {
        close(fd);
        fail(err, errlen, "airframe file '%s': %s", path, strerror(errno));
        return NULL;
    }
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    while (buf) {
        if (len + 1 >= cap) {
            if (cap >= (1u << 20)) {
                free(buf);
                fclose(f);
                fail(err, errlen, "airframe file '%s': larger than 1 MiB", path);
                return NULL;
            }
            char *nb = realloc(buf, cap * 2);
            if (!nb) { free(buf); buf = NULL; break; }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + len, 1, cap - 1 - len, f);
        len += got;
        if (got == 0) break;
    }
    int rd_err = ferror(f);
    fclose(f);
    if (!buf) {
        fail(err, errlen, "airframe file '%s': out of memory", path);
        return NULL;
    }
    if (rd_err) {
        free(buf);
        fail(err, errlen, "airframe file '%s': read error", path);
        return NULL;
    }
    buf[len] = '\0';
    return buf;
}

int airframe_load(const char *name_or_path, airframe_t *af, char *err, size_t errlen)
{
    if (!name_or_path || !*name_or_path) return fail(err, errlen, "airframe: empty name");
    if (!is_path(name_or_path)) {
        const char *text = builtin_text(name_or_path);
        if (!text)
            return fail(err, errlen, "unknown airframe '%s' (built-in: paper, x525; or a path to a .json file)",
                        name_or_path);
        return airframe_parse(text, name_or_path, af, err, errlen);
    }
    char *text = read_file(name_or_path, err, errlen);
    if (!text) return -1;
    int rc = airframe_parse(text, name_or_path, af, err, errlen);
    free(text);
    return rc;
}

static json_t *sourced(json_t *value, const char *source)
{
    return json_pack("{s:o, s:s}", "value", value, "source", source);
}

/* jansson writes reals with 17 digits (0.0192 as 0.019199999999999998); rewrite each
 * number outside strings in the fewest digits that read back as the same double. */
static char *shortest_numbers(const char *text)
{
    size_t n = strlen(text);
    char *out = malloc(n + 1);
    if (!out) return NULL;
    size_t o = 0;
    bool in_str = false;
    for (size_t i = 0; i < n;) {
        char ch = text[i];
        if (in_str) {
            out[o++] = ch;
            i++;
            if (ch == '\\' && i < n) out[o++] = text[i++];
            else if (ch == '"') in_str = false;
            continue;
        }
        if (ch == '"') in_str = true;
        if (ch == '-' || (ch >= '0' && ch <= '9')) {
            char *end;
            double v = strtod(text + i, &end);
            char buf[40];
            for (int prec = 1; prec <= 17; prec++) {
                snprintf(buf, sizeof buf, "%.*g", prec, v);
                if (strtod(buf, NULL) == v) break;
            }
            size_t len = strlen(buf), tok = (size_t)(end - (text + i));
            if (tok == 0) { /* a lone '-': not a number, copy it */
                out[o++] = ch;
                i++;
                continue;
            }
            const char *src = len <= tok ? buf : text + i;
            if (len > tok) len = tok;
            memcpy(out + o, src, len);
            o += len;
            i += tok;
            continue;
        }
        out[o++] = ch;
        i++;
    }
    out[o] = '\0';
    return out;
}

char *airframe_to_json(const airframe_t *af)
{
    json_t *root = json_object();
    if (!root) return NULL;
    json_object_set_new(root, "name", json_string(af->name));
    json_object_set_new(root, "description", json_string(af->description));
    for (size_t i = 0; i < NSCALARS; i++) {
        double v = *(const double *)((const char *)af + scalars[i].offset);
        json_object_set_new(root, scalars[i].name, sourced(json_real(v), af->source[i]));
    }
    json_object_set_new(root, "ground",
                        sourced(json_boolean(af->ground), af->source[AIRFRAME_F_ground]));
    json_t *motors = json_array();
    for (int i = 0; i < AIRFRAME_MOTORS; i++) {
        const airframe_motor_t *m = &af->motor[i];
        json_array_append_new(
            motors, json_pack("{s:i, s:s, s:s, s:o, s:o}", "number", i + 1, "position",
                              m->position, "spin", m->spin > 0 ? "ccw" : "cw", "x_m",
                              sourced(json_real(m->x_m), m->source), "y_m",
                              sourced(json_real(m->y_m), m->source)));
    }
    json_object_set_new(root, "motors", motors);
    char *text = json_dumps(root, JSON_INDENT(2) | JSON_PRESERVE_ORDER | JSON_REAL_PRECISION(17));
    json_decref(root);
    if (!text) return NULL;
    char *shorter = shortest_numbers(text);
    free(text);
    return shorter;
}

double airframe_pwm_to_rads(const airframe_t *af, double pwm_us)
{
    if (!(pwm_us >= af->esc_min_us)) return 0.0;
    if (pwm_us >= af->esc_max_us) return af->esc_max_rads;
    double u = (pwm_us - af->esc_min_us) / (af->esc_max_us - af->esc_min_us);
    return af->esc_idle_rads + u * (af->esc_max_rads - af->esc_idle_rads);
}

double airframe_rads_to_pwm(const airframe_t *af, double rads)
{
    double span = af->esc_max_rads - af->esc_idle_rads;
    if (!(rads > af->esc_idle_rads) || span <= 0.0) return af->esc_min_us;
    if (rads >= af->esc_max_rads) return af->esc_max_us;
    return af->esc_min_us + (rads - af->esc_idle_rads) / span * (af->esc_max_us - af->esc_min_us);
}

double airframe_hover_rads(const airframe_t *af)
{
    return sqrt(af->mass_kg * af->g_ms2 / (4.0 * af->k_thrust));
}

/* ArduCopter's quad X outputs in order: quadrant (signs of x and y, FRD) and spin. */
static const struct {
    int sx, sy, spin;
    const char *where;
} quadx_outputs[AIRFRAME_MOTORS] = {
    {+1, +1, +1, "front-right"}, {-1, -1, +1, "rear-left"},
    {+1, -1, -1, "front-left"},  {-1, +1, -1, "rear-right"},
};

static int sign_of(double v) { return v > 0 ? 1 : v < 0 ? -1 : 0; }

static const char *spin_name(int spin) { return spin > 0 ? "ccw" : "cw"; }

int airframe_quadx_map(const airframe_t *af, int motor_of_output[AIRFRAME_MOTORS], char *err,
                       size_t errlen)
{
    for (int o = 0; o < AIRFRAME_MOTORS; o++) {
        int found = -1;
        for (int m = 0; m < AIRFRAME_MOTORS; m++) {
            if (sign_of(af->motor[m].x_m) != quadx_outputs[o].sx ||
                sign_of(af->motor[m].y_m) != quadx_outputs[o].sy)
                continue;
            if (found >= 0)
                return fail(err, errlen, "airframe %s is not a quad X: motors %d and %d are "
                                         "both %s",
                            af->name, found + 1, m + 1, quadx_outputs[o].where);
            found = m;
        }
        if (found < 0)
            return fail(err, errlen, "airframe %s is not a quad X: no motor %s (x_m %s 0, "
                                     "y_m %s 0) for output %d (a plus frame's are on the axes)",
                        af->name, quadx_outputs[o].where, quadx_outputs[o].sx > 0 ? ">" : "<",
                        quadx_outputs[o].sy > 0 ? ">" : "<", o + 1);
        if (af->motor[found].spin != quadx_outputs[o].spin)
            return fail(err, errlen, "airframe %s is not a quad X: motor %d (%s) spins %s, "
                                     "output %d there %s",
                        af->name, found + 1, quadx_outputs[o].where,
                        spin_name(af->motor[found].spin), o + 1,
                        spin_name(quadx_outputs[o].spin));
        motor_of_output[o] = found;
    }
    return 0;
}
