/* Host test of the C API (x86-64, gcc), linked against the host librom_infer_c.a and run by
 * check.sh under AddressSanitizer + UndefinedBehaviorSanitizer and under valgrind:
 *
 *  1. a 500 s run (10 000 steps of 0.05 s) of the f32 and the int8 study model equals host
 *     rom-infer bit for bit (the expected lines come from rom-infer's examples/make_model.rs);
 *     a reset replays the same bits; two states driven by one model stay independent;
 *     the same 500 s of two play models with an envelope and a play mix, 8 and 32 operators per
 *     channel (rom-infer's examples/make_model.rs; the 32-operator one has the hysteretic
 *     default's shape), and of the 8-operator one with an inertia correction (format v6, whose
 *     forcing history lives in the state), outputs, latents and envelope flags, in a heap state
 *     of exactly sizeof(rom_state_t) bytes; built with ROM_INFER_STATE_P8 (816-byte rom_state_t) the
 *     32-operator model is refused at reset with the storage untouched;
 *  2. every bad input gives its own status code: NULL, misaligned and overlapping pointers,
 *     uninitialised model, state never reset, non-finite forcing (state left unchanged), DOF
 *     index and buffer length, and one corrupted model file per rom_infer::Error variant that
 *     rom_model_init can meet, each made here by editing a valid file as FORMAT.md describes
 *     (with this file's own CRC-32), in a heap buffer of exactly its length so a read past the
 *     end is caught.
 *
 * Usage: host_test MODEL_F32 MODEL_INT8 FORCING EXPECTED_F32 EXPECTED_INT8
 *                  MODEL_MIX8 EXPECTED_MIX8 MODEL_MIX32 EXPECTED_MIX32
 *                  MODEL_INERTIA8 EXPECTED_INERTIA8
 * Prints one line per failed check and "N passed, N failed"; exit status 0 only if none failed. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rom_infer.h"

static int passed, failed;

#define CHECK(cond, ...)                                                                           \
    do {                                                                                           \
        if (cond) {                                                                                \
            passed++;                                                                              \
        } else {                                                                                   \
            failed++;                                                                              \
            printf("FAIL %s:%d: ", __FILE__, __LINE__);                                            \
            printf(__VA_ARGS__);                                                                   \
            printf("\n");                                                                          \
        }                                                                                          \
    } while (0)

#define CHECK_STATUS(got, want, what)                                                              \
    do {                                                                                           \
        const rom_status got_ = (got);                                                           \
        CHECK(got_ == (want), "%s: status %d (%s), expected %d (%s)", what, (int)got_,           \
              rom_status_str(got_), (int)(want), rom_status_str(want));                           \
    } while (0)

/* ---- files ---------------------------------------------------------------------------- */

typedef struct {
    uint8_t *bytes; /* malloc'd, exactly len bytes (malloc's alignment suits rom_model_init) */
    size_t len;
} buffer;

static buffer read_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    long size = -1;
    if (f != NULL && fseek(f, 0, SEEK_END) == 0) {
        size = ftell(f);
    }
    if (size <= 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "host_test: cannot read %s\n", path);
        exit(2);
    }
    buffer b = {malloc((size_t)size), (size_t)size};
    if (b.bytes == NULL || fread(b.bytes, 1, b.len, f) != b.len) {
        fprintf(stderr, "host_test: cannot read %s\n", path);
        exit(2);
    }
    fclose(f);
    return b;
}

static buffer copy_of(const buffer *src, size_t len)
{
    buffer b = {malloc(len > 0 ? len : 1), len};
    if (b.bytes == NULL) {
        exit(2);
    }
    memcpy(b.bytes, src->bytes, len < src->len ? len : src->len);
    return b;
}

/* ---- the model-file format (FORMAT.md), independently of rom-infer ---------------------- */

/* CRC-32/ISO-HDLC, bitwise (the zlib checksum). */
static uint32_t crc32(const uint8_t *p, size_t n)
{
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) {
            c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
        }
    }
    return ~c;
}

/* Rewrites the last four bytes with the CRC-32 of the rest, so an edit reaches the checks
 * behind the CRC. */
static void reseal(buffer *b)
{
    const uint32_t c = crc32(b->bytes, b->len - 4);
    for (int i = 0; i < 4; i++) {
        b->bytes[b->len - 4 + (size_t)i] = (uint8_t)(c >> (8 * i));
    }
}

static size_t read_varint(const buffer *b, size_t *pos)
{
    size_t v = 0;
    for (int shift = 0; *pos < b->len && shift < 64; shift += 7) {
        const uint8_t byte = b->bytes[(*pos)++];
        v |= (size_t)(byte & 0x7Fu) << shift;
        if ((byte & 0x80u) == 0) {
            return v;
        }
    }
    fprintf(stderr, "host_test: bad varint in the valid model file\n");
    exit(2);
}

/* Offsets of the fields a test edits, found by walking the layout of FORMAT.md. */
typedef struct {
    size_t dims[5];       /* offsets of the dimension varints (study: one byte each) */
    size_t activation[2]; /* dec1, dec2 */
    size_t names_len;     /* offset of the dof_names length varint */
    size_t names;         /* offset of the first name byte */
    size_t names_bytes;
    size_t blob_len[7];  /* offset of the data-length varint of blobs 8..14 */
    size_t blob_data[7]; /* offset of their first data byte */
    size_t blob_bytes[7];
} layout;

enum { FORCING_OFFSET, FORCING_SCALE, LATENT_OFFSET, LATENT_SCALE, OUTPUT_OFFSET, OUTPUT_SCALE, Z_INIT };

static layout walk(const buffer *b)
{
    layout l;
    size_t pos = 4; /* magic */
    (void)read_varint(b, &pos); /* version */
    (void)read_varint(b, &pos); /* precision */
    for (int i = 0; i < 5; i++) {
        l.dims[i] = pos;
        (void)read_varint(b, &pos);
    }
    for (int i = 0; i < 2; i++) {
        l.activation[i] = pos;
        (void)read_varint(b, &pos);
    }
    pos += 4; /* dt_s */
    l.names_len = pos;
    l.names_bytes = read_varint(b, &pos);
    l.names = pos;
    pos += l.names_bytes;
    for (int i = 0; i < 7; i++) {
        pos += read_varint(b, &pos); /* padding */
        l.blob_len[i] = pos;
        l.blob_bytes[i] = read_varint(b, &pos);
        l.blob_data[i] = pos;
        pos += l.blob_bytes[i];
    }
    return l;
}

/* `b` with `remove` bytes at `at` replaced by the `insert_len` bytes of `insert`. */
static buffer spliced(const buffer *b, size_t at, size_t remove, const uint8_t *insert,
                      size_t insert_len)
{
    buffer r = {malloc(b->len - remove + insert_len), b->len - remove + insert_len};
    if (r.bytes == NULL) {
        exit(2);
    }
    memcpy(r.bytes, b->bytes, at);
    if (insert_len > 0) {
        memcpy(r.bytes + at, insert, insert_len);
    }
    memcpy(r.bytes + at + insert_len, b->bytes + at + remove, b->len - at - remove);
    return r;
}

static void put_f32(buffer *b, size_t at, float v)
{
    memcpy(b->bytes + at, &v, 4); /* x86-64 is little-endian, as the file */
}

/* ---- the 500 s run ---------------------------------------------------------------------- */

static uint32_t bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, 4);
    return u;
}

/* The line the Rust tools print for one step: "S<k> <62 outputs> | <4 latents>", and for a
 * model with an envelope " | 1" outside it or " | 0" inside (`envelope` NONE: no flag). */
static void format_step(char *line, size_t cap, size_t k, const float *x, const float *z,
                        rom_envelope envelope)
{
    size_t n = (size_t)snprintf(line, cap, "S%04zu", k);
    for (size_t i = 0; i < ROM_OUTPUTS; i++) {
        n += (size_t)snprintf(line + n, cap - n, " %08x", bits(x[i]));
    }
    n += (size_t)snprintf(line + n, cap - n, " |");
    for (size_t i = 0; i < ROM_LATENT; i++) {
        n += (size_t)snprintf(line + n, cap - n, " %08x", bits(z[i]));
    }
    if (envelope != ROM_ENVELOPE_NONE) {
        snprintf(line + n, cap - n, " | %d", envelope >= ROM_ENVELOPE_OUTSIDE_ELLIPSOID);
    }
}

/* Splits the expected-output file into lines (in place). */
static char **lines_of(buffer *text, size_t *count)
{
    size_t n = 0;
    for (size_t i = 0; i < text->len; i++) {
        n += text->bytes[i] == '\n';
    }
    char **lines = malloc((n + 1) * sizeof *lines);
    if (lines == NULL) {
        exit(2);
    }
    size_t k = 0, start = 0;
    for (size_t i = 0; i < text->len; i++) {
        if (text->bytes[i] == '\n') {
            text->bytes[i] = '\0';
            lines[k++] = (char *)text->bytes + start;
            start = i + 1;
        }
    }
    *count = n;
    return lines;
}

/* Runs steps first..first+steps on `state` and counts the lines that differ from `expected`. */
static size_t run_and_compare(const rom_model_t *model, rom_state_t *state, const float *forcing,
                              size_t first, size_t steps, char **expected, const char *what)
{
    char line[1024];
    size_t mismatches = 0;
    for (size_t k = first; k < first + steps; k++) {
        float x[ROM_OUTPUTS], z[ROM_LATENT];
        rom_envelope e = ROM_ENVELOPE_NONE;
        rom_status s = rom_step(model, state, &forcing[4 * k], x);
        if (s == ROM_STATUS_OK) {
            s = rom_state_latent(state, z);
        }
        if (s == ROM_STATUS_OK) {
            s = rom_state_envelope(state, &e);
        }
        if (s != ROM_STATUS_OK) {
            CHECK(0, "%s: step %zu failed: %s", what, k, rom_status_str(s));
            return steps;
        }
        format_step(line, sizeof line, k, x, z, e);
        if (strcmp(line, expected[k]) != 0) {
            if (mismatches == 0) {
                printf("%s: first difference at step %zu\n  C:    %.100s\n  Rust: %.100s\n", what,
                       k, line, expected[k]);
            }
            mismatches++;
        }
    }
    return mismatches;
}

static void long_run(const char *model_path, const char *expected_path, const buffer *forcing_file,
                     rom_precision precision, const char *what)
{
    buffer file = read_file(model_path);
    buffer text = read_file(expected_path);
    size_t lines = 0;
    char **expected = lines_of(&text, &lines);
    const float *forcing = (const float *)(const void *)forcing_file->bytes;
    const size_t steps = forcing_file->len / 16;

    static rom_model_t model;
    static rom_state_t state, other;
    CHECK_STATUS(rom_model_init(file.bytes, file.len, &model), ROM_STATUS_OK, what);
    CHECK(rom_model_precision(&model) == precision, "%s: precision %d", what,
          (int)rom_model_precision(&model));
    CHECK(rom_model_dt_s(&model) == 0.05f, "%s: dt %g s", what, (double)rom_model_dt_s(&model));
    CHECK(lines == steps && steps == 10000, "%s: %zu expected lines for %zu forcing steps", what,
          lines, steps);
    CHECK_STATUS(rom_state_reset(&model, &state), ROM_STATUS_OK, what);
    CHECK(steps * rom_model_dt_s(&model) >= 500.0f, "%s: %zu steps are under 500 s", what, steps);
    size_t bad = run_and_compare(&model, &state, forcing, 0, steps, expected, what);
    CHECK(bad == 0, "%s: %zu of %zu steps differ from host rom-infer", what, bad, steps);

    /* A reset forgets the history: the first 500 steps replay bit for bit. */
    CHECK_STATUS(rom_state_reset(&model, &state), ROM_STATUS_OK, what);
    bad = run_and_compare(&model, &state, forcing, 0, 500, expected, what);
    CHECK(bad == 0, "%s: replay after reset: %zu steps differ", what, bad);

    /* One model, two states, interleaved: each follows its own history. */
    CHECK_STATUS(rom_state_reset(&model, &state), ROM_STATUS_OK, what);
    CHECK_STATUS(rom_state_reset(&model, &other), ROM_STATUS_OK, what);
    bad = 0;
    for (size_t k = 0; k < 300; k++) {
        const float still[ROM_FORCING] = {0};
        float x[ROM_OUTPUTS];
        CHECK_STATUS(rom_step(&model, &other, still, x), ROM_STATUS_OK, what);
        bad += run_and_compare(&model, &state, forcing, k, 1, expected, what);
    }
    CHECK(bad == 0, "%s: a second state changed the first: %zu steps differ", what, bad);

    /* State storage holds no pointer: a memcpy'd state continues identically. */
    rom_state_t copy;
    memcpy(&copy, &state, sizeof copy);
    float xa[ROM_OUTPUTS], xb[ROM_OUTPUTS];
    CHECK_STATUS(rom_step(&model, &state, &forcing[4 * 300], xa), ROM_STATUS_OK, what);
    CHECK_STATUS(rom_step(&model, &copy, &forcing[4 * 300], xb), ROM_STATUS_OK, what);
    CHECK(memcmp(xa, xb, sizeof xa) == 0, "%s: a copied state diverges", what);

    free(expected);
    free(text.bytes);
    free(file.bytes);
}

/* A play model (envelope, play mix): the 500 s run, a replay after reset, and a memcpy'd state
 * that continues identically and compares equal with memcmp (every byte of the storage is
 * initialised: valgrind would report a memcmp over uninitialised bytes). The state is a heap
 * block of exactly sizeof(rom_state_t) bytes, so valgrind also sees any access by the library
 * past the caller's storage. A model whose state does not fit (32 operators per channel in a
 * ROM_INFER_STATE_P8 build) must be refused at reset with the storage untouched. */
static void play_run(const char *model_path, const char *expected_path,
                     const buffer *forcing_file, int32_t play, const char *what)
{
    buffer file = read_file(model_path);
    buffer text = read_file(expected_path);
    size_t lines = 0;
    char **expected = lines_of(&text, &lines);
    const float *forcing = (const float *)(const void *)forcing_file->bytes;
    const size_t steps = forcing_file->len / 16;
    rom_state_t *state = malloc(sizeof *state);
    rom_state_t *copy = malloc(sizeof *copy);
    if (state == NULL || copy == NULL) {
        exit(2);
    }

    static rom_model_t model;
    CHECK_STATUS(rom_model_init(file.bytes, file.len, &model), ROM_STATUS_OK, what);
    CHECK(rom_model_play_count(&model) == play, "%s: play count %d", what,
          (int)rom_model_play_count(&model));
    CHECK(lines == steps && steps == 10000, "%s: %zu expected lines for %zu forcing steps", what,
          lines, steps);
    const int fits = play <= 8 || sizeof(rom_state_t) >= ROM_STATE_FULL_BYTES;
    memset(state, 0x5a, sizeof *state);
    CHECK_STATUS(rom_state_reset(&model, state), fits ? ROM_STATUS_OK : ROM_STATUS_STATE_TOO_SMALL,
                 what);
    if (!fits) {
        size_t touched = 0;
        for (size_t i = 0; i < sizeof *state; i++) {
            touched += ((const uint8_t *)state)[i] != 0x5a;
        }
        CHECK(touched == 0, "%s: a refused reset wrote %zu bytes", what, touched);
        CHECK_STATUS(rom_state_latent(state, (float[ROM_LATENT]){0}), ROM_STATUS_STATE_NOT_RESET,
                     what);
    } else {
        rom_envelope e = ROM_ENVELOPE_NONE;
        CHECK_STATUS(rom_state_envelope(state, &e), ROM_STATUS_OK, what);
        CHECK(e == ROM_ENVELOPE_INSIDE, "%s: envelope %d after a reset", what, (int)e);
        size_t bad = run_and_compare(&model, state, forcing, 0, steps, expected, what);
        CHECK(bad == 0, "%s: %zu of %zu steps differ from host rom-infer", what, bad, steps);
        size_t outside = 0;
        for (size_t k = 0; k < lines; k++) {
            const size_t n = strlen(expected[k]);
            outside += n > 0 && expected[k][n - 1] == '1';
        }
        printf("%s: %zu of %zu steps outside the envelope\n", what, outside, lines);

        CHECK_STATUS(rom_state_reset(&model, state), ROM_STATUS_OK, what);
        bad = run_and_compare(&model, state, forcing, 0, 500, expected, what);
        CHECK(bad == 0, "%s: replay after reset: %zu steps differ", what, bad);

        memcpy(copy, state, sizeof *copy);
        CHECK(memcmp(copy, state, sizeof *copy) == 0, "%s: a copied state differs", what);
        float xa[ROM_OUTPUTS], xb[ROM_OUTPUTS];
        CHECK_STATUS(rom_step(&model, state, &forcing[4 * 500], xa), ROM_STATUS_OK, what);
        CHECK_STATUS(rom_step(&model, copy, &forcing[4 * 500], xb), ROM_STATUS_OK, what);
        CHECK(memcmp(xa, xb, sizeof xa) == 0 && memcmp(copy, state, sizeof *copy) == 0,
              "%s: a copied state diverges", what);
    }
    free(copy);
    free(state);
    free(expected);
    free(text.bytes);
    free(file.bytes);
}

/* ---- bad inputs ------------------------------------------------------------------------- */

/* A pointer `offset` bytes past `base`, of any pointer type, made through an integer so that a
 * misaligned address is not itself undefined behaviour in C. */
#define AT(type, base, offset) ((type *)(uintptr_t)((uintptr_t)(base) + (offset)))

static void expect_file_status(const buffer *b, rom_status want, const char *what)
{
    static rom_model_t model;
    CHECK_STATUS(rom_model_init(b->bytes, b->len, &model), want, what);
    /* A rejected file leaves the storage "not initialised". */
    CHECK((want == ROM_STATUS_OK) == (rom_model_precision(&model) != ROM_PRECISION_NONE),
          "%s: model state after init", what);
}

static void bad_files(const char *model_path)
{
    const buffer good = read_file(model_path);
    const layout l = walk(&good);
    buffer b;

    expect_file_status(&good, ROM_STATUS_OK, "valid file");

    b = copy_of(&good, 8);
    expect_file_status(&b, ROM_STATUS_FILE_TRUNCATED, "8-byte prefix");
    free(b.bytes);
    b = copy_of(&good, 0);
    expect_file_status(&b, ROM_STATUS_FILE_TRUNCATED, "empty file");
    free(b.bytes);
    b = copy_of(&good, good.len - 1);
    expect_file_status(&b, ROM_STATUS_FILE_CRC_MISMATCH, "last byte cut");
    free(b.bytes);

    b = copy_of(&good, good.len);
    b.bytes[0] = 'X';
    expect_file_status(&b, ROM_STATUS_FILE_BAD_MAGIC, "magic");
    free(b.bytes);

    b = copy_of(&good, good.len);
    b.bytes[4] = 7; /* one past the newest version this build reads */
    expect_file_status(&b, ROM_STATUS_FILE_UNSUPPORTED_VERSION, "version 7");
    free(b.bytes);

    b = copy_of(&good, good.len);
    b.bytes[good.len / 2] ^= 0x10;
    expect_file_status(&b, ROM_STATUS_FILE_CRC_MISMATCH, "flipped bit");
    free(b.bytes);

    /* A dof_names length of 2^32 - 1: the body runs past the end. */
    {
        size_t pos = l.names_len;
        (void)read_varint(&good, &pos);
        const uint8_t huge[5] = {0xFF, 0xFF, 0xFF, 0xFF, 0x0F};
        b = spliced(&good, l.names_len, pos - l.names_len, huge, sizeof huge);
        reseal(&b);
        expect_file_status(&b, ROM_STATUS_FILE_DECODE, "hostile names length");
        free(b.bytes);
    }

    /* One more name character: every array after the names moves off its 4-byte boundary. */
    {
        uint8_t len_and_name[3];
        const size_t n = l.names_bytes + 1;
        CHECK(n >= 128 && n < 16384, "names length %zu is not a two-byte varint", n);
        len_and_name[0] = (uint8_t)(0x80u | (n & 0x7Fu));
        len_and_name[1] = (uint8_t)(n >> 7);
        len_and_name[2] = 'z';
        buffer longer = spliced(&good, l.names + l.names_bytes, 0, &len_and_name[2], 1);
        buffer relen = spliced(&longer, l.names_len, 2, len_and_name, 2);
        reseal(&relen);
        expect_file_status(&relen, ROM_STATUS_FILE_MISALIGNED_ARRAY, "unpadded array");
        free(longer.bytes);
        free(relen.bytes);
    }

    b = spliced(&good, good.len - 4, 0, (const uint8_t *)"\0", 1);
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_TRAILING_BYTES, "byte before the CRC");
    free(b.bytes);

    b = copy_of(&good, good.len);
    CHECK(b.bytes[l.dims[2]] == 45, "hidden dimension byte is %d", b.bytes[l.dims[2]]);
    b.bytes[l.dims[2]] = 44;
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_DIMENSION_MISMATCH, "44 LSTM cells");
    free(b.bytes);

    /* z_init with three values instead of four (the arrays after it stay aligned). */
    {
        CHECK(l.blob_bytes[Z_INIT] == 16 && good.bytes[l.blob_len[Z_INIT]] == 16,
              "z_init is %zu bytes", l.blob_bytes[Z_INIT]);
        buffer shorter = spliced(&good, l.blob_data[Z_INIT] + 12, 4, NULL, 0);
        shorter.bytes[l.blob_len[Z_INIT]] = 12;
        reseal(&shorter);
        expect_file_status(&shorter, ROM_STATUS_FILE_BAD_LENGTH, "z_init of 3 values");
        free(shorter.bytes);
    }

    b = copy_of(&good, good.len);
    put_f32(&b, l.blob_data[FORCING_OFFSET], NAN);
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_NON_FINITE, "NaN forcing offset");
    free(b.bytes);

    b = copy_of(&good, good.len);
    put_f32(&b, l.blob_data[OUTPUT_OFFSET] + 8, INFINITY);
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_NON_FINITE, "infinite output offset");
    free(b.bytes);

    b = copy_of(&good, good.len);
    put_f32(&b, l.blob_data[FORCING_SCALE], 0.0f);
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_NON_POSITIVE_SCALE, "zero forcing scale");
    free(b.bytes);

    b = copy_of(&good, good.len);
    put_f32(&b, l.blob_data[LATENT_SCALE] + 4, -1.0f);
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_NON_POSITIVE_SCALE, "negative latent scale");
    free(b.bytes);

    b = copy_of(&good, good.len);
    put_f32(&b, l.blob_data[Z_INIT], 1.5f);
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_OUT_OF_RANGE, "z_init 1.5");
    free(b.bytes);

    b = copy_of(&good, good.len);
    CHECK(b.bytes[l.activation[0]] == 1, "dec1 activation is %d", b.bytes[l.activation[0]]);
    b.bytes[l.activation[0]] = 0;
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_UNSUPPORTED_ACTIVATION, "identity dec1");
    free(b.bytes);

    b = copy_of(&good, good.len);
    b.bytes[l.names] = ' ';
    reseal(&b);
    expect_file_status(&b, ROM_STATUS_FILE_BAD_DOF_NAMES, "space in a DOF name");
    free(b.bytes);

    /* The same valid bytes one address further on. */
    {
        buffer shifted = {malloc(good.len + 1), good.len + 1};
        if (shifted.bytes == NULL) {
            exit(2);
        }
        memcpy(shifted.bytes + 1, good.bytes, good.len);
        static rom_model_t model;
        CHECK_STATUS(rom_model_init(shifted.bytes + 1, good.len, &model),
                     ROM_STATUS_FILE_MISALIGNED, "file at an odd address");
        free(shifted.bytes);
    }

    static rom_model_t model;
    CHECK_STATUS(rom_model_init(good.bytes, SIZE_MAX, &model), ROM_STATUS_FILE_TOO_LARGE,
                 "length SIZE_MAX");
    CHECK_STATUS(rom_model_init(NULL, good.len, &model), ROM_STATUS_NULL_ARGUMENT, "NULL file");
    CHECK_STATUS(rom_model_init(good.bytes, good.len, NULL), ROM_STATUS_NULL_ARGUMENT,
                 "NULL model");
    {
        _Alignas(8) static unsigned char raw[sizeof(rom_model_t) + 8];
        CHECK_STATUS(rom_model_init(good.bytes, good.len, AT(rom_model_t, raw, 4)),
                     ROM_STATUS_MISALIGNED_ARGUMENT, "model storage at +4");
    }
    {
        /* Model storage inside the file's own buffer. */
        buffer big = copy_of(&good, good.len);
        CHECK_STATUS(rom_model_init(big.bytes, big.len, AT(rom_model_t, big.bytes, 64)),
                     ROM_STATUS_OVERLAP, "model storage inside the file");
        free(big.bytes);
    }

    /* A failed init invalidates the model that was there. */
    CHECK_STATUS(rom_model_init(good.bytes, good.len, &model), ROM_STATUS_OK, "re-init");
    CHECK_STATUS(rom_model_init(good.bytes, 8, &model), ROM_STATUS_FILE_TRUNCATED, "bad re-init");
    static rom_state_t state;
    CHECK_STATUS(rom_state_reset(&model, &state), ROM_STATUS_NOT_INITIALISED,
                 "reset with a model whose re-init failed");
    free(good.bytes);
}

static void bad_calls(const char *model_path)
{
    const buffer file = read_file(model_path);
    static rom_model_t model, zero_model;
    static rom_state_t state, zero_state;
    float x[ROM_OUTPUTS] = {0}, z[ROM_LATENT];
    const float u[ROM_FORCING] = {1.0e6f, -2.0e6f, 3.0e7f, -4.0e7f};
    char name[8];

    /* Zero-filled storage is "not initialised" / "not reset", never used. */
    CHECK_STATUS(rom_state_reset(&zero_model, &state), ROM_STATUS_NOT_INITIALISED, "zero model");
    CHECK_STATUS(rom_step(&zero_model, &state, u, x), ROM_STATUS_NOT_INITIALISED,
                 "step, zero model");
    CHECK(rom_model_dt_s(&zero_model) == 0.0f, "dt of a zero model");
    CHECK(rom_model_precision(&zero_model) == ROM_PRECISION_NONE, "precision of a zero model");
    CHECK_STATUS(rom_dof_name(&zero_model, 0, name, sizeof name), ROM_STATUS_NOT_INITIALISED,
                 "name, zero model");
    CHECK(rom_model_dt_s(NULL) == 0.0f, "dt of NULL");
    CHECK(rom_model_precision(NULL) == ROM_PRECISION_NONE, "precision of NULL");

    CHECK_STATUS(rom_model_init(file.bytes, file.len, &model), ROM_STATUS_OK, "init");
    CHECK_STATUS(rom_step(&model, &zero_state, u, x), ROM_STATUS_STATE_NOT_RESET,
                 "step, zero state");
    CHECK_STATUS(rom_state_latent(&zero_state, z), ROM_STATUS_STATE_NOT_RESET,
                 "latent, zero state");

    CHECK_STATUS(rom_state_reset(NULL, &state), ROM_STATUS_NULL_ARGUMENT, "reset, NULL model");
    CHECK_STATUS(rom_state_reset(&model, NULL), ROM_STATUS_NULL_ARGUMENT, "reset, NULL state");
    CHECK_STATUS(rom_state_reset(&model, &state), ROM_STATUS_OK, "reset");
    CHECK_STATUS(rom_step(NULL, &state, u, x), ROM_STATUS_NULL_ARGUMENT, "step, NULL model");
    CHECK_STATUS(rom_step(&model, NULL, u, x), ROM_STATUS_NULL_ARGUMENT, "step, NULL state");
    CHECK_STATUS(rom_step(&model, &state, NULL, x), ROM_STATUS_NULL_ARGUMENT, "step, NULL forcing");
    CHECK_STATUS(rom_step(&model, &state, u, NULL), ROM_STATUS_NULL_ARGUMENT, "step, NULL out");
    CHECK_STATUS(rom_state_latent(NULL, z), ROM_STATUS_NULL_ARGUMENT, "latent, NULL state");
    CHECK_STATUS(rom_state_latent(&state, NULL), ROM_STATUS_NULL_ARGUMENT, "latent, NULL out");

    {
        _Alignas(8) static unsigned char raw[sizeof(rom_model_t) + sizeof(rom_state_t) + 64];
        _Alignas(8) static unsigned char floats[(ROM_OUTPUTS + 2) * sizeof(float)];
        rom_state_t *odd_state = AT(rom_state_t, raw, 2);
        CHECK_STATUS(rom_state_reset(&model, odd_state), ROM_STATUS_MISALIGNED_ARGUMENT,
                     "reset, state at +2");
        CHECK_STATUS(rom_step(&model, odd_state, u, x), ROM_STATUS_MISALIGNED_ARGUMENT,
                     "step, state at +2");
        CHECK_STATUS(rom_step(AT(const rom_model_t, raw, 4), &state, u, x),
                     ROM_STATUS_MISALIGNED_ARGUMENT, "step, model at +4");
        CHECK_STATUS(rom_step(&model, &state, AT(const float, floats, 1), x),
                     ROM_STATUS_MISALIGNED_ARGUMENT, "step, forcing at +1");
        CHECK_STATUS(rom_step(&model, &state, u, AT(float, floats, 2)),
                     ROM_STATUS_MISALIGNED_ARGUMENT, "step, out at +2");
        CHECK_STATUS(rom_state_latent(&state, AT(float, floats, 3)),
                     ROM_STATUS_MISALIGNED_ARGUMENT, "latent, out at +3");
        CHECK(rom_model_dt_s(AT(const rom_model_t, raw, 4)) == 0.0f, "dt, model at +4");
    }

    /* Overlapping arguments. */
    CHECK_STATUS(rom_step(&model, &state, u, AT(float, &state, 16)), ROM_STATUS_OVERLAP,
                 "out inside the state");
    CHECK_STATUS(rom_step(&model, &state, u, AT(float, &model, 8)), ROM_STATUS_OVERLAP,
                 "out inside the model");
    CHECK_STATUS(rom_step(&model, AT(rom_state_t, &model, 0), u, x), ROM_STATUS_OVERLAP,
                 "state on the model");
    CHECK_STATUS(rom_state_reset(&model, AT(rom_state_t, &model, 8)), ROM_STATUS_OVERLAP,
                 "reset, state inside the model");
    CHECK_STATUS(rom_state_latent(&state, AT(float, &state, 4)), ROM_STATUS_OVERLAP,
                 "latent inside the state");
    CHECK_STATUS(rom_dof_name(&model, 0, AT(char, &model, 3), 4), ROM_STATUS_OVERLAP,
                 "name inside the model");

    /* Non-finite forcing: refused, state and out untouched. */
    CHECK_STATUS(rom_step(&model, &state, u, x), ROM_STATUS_OK, "a good step");
    static rom_state_t before;
    float x_before[ROM_OUTPUTS];
    memcpy(&before, &state, sizeof before);
    memcpy(x_before, x, sizeof x);
    const float nan_u[ROM_FORCING] = {1.0e6f, NAN, 0.0f, 0.0f};
    const float inf_u[ROM_FORCING] = {0.0f, 0.0f, 0.0f, -INFINITY};
    CHECK_STATUS(rom_step(&model, &state, nan_u, x), ROM_STATUS_NON_FINITE_FORCING, "NaN fy");
    CHECK_STATUS(rom_step(&model, &state, inf_u, x), ROM_STATUS_NON_FINITE_FORCING, "-inf my");
    CHECK(memcmp(&before, &state, sizeof state) == 0, "a refused step changed the state");
    CHECK(memcmp(x_before, x, sizeof x) == 0, "a refused step wrote out");

    /* DOF names. */
    CHECK_STATUS(rom_dof_name(&model, 0, name, sizeof name), ROM_STATUS_OK, "name 0");
    CHECK(strcmp(name, "x1") == 0, "name 0 is '%s'", name);
    for (size_t i = 0; i < ROM_OUTPUTS; i++) {
        char want[8];
        snprintf(want, sizeof want, "%c%zu", i < 31 ? 'x' : 'y', i % 31 + 1);
        CHECK(rom_dof_name(&model, i, name, sizeof name) == ROM_STATUS_OK &&
                  strcmp(name, want) == 0,
              "name %zu is '%s', expected '%s'", i, name, want);
    }
    CHECK_STATUS(rom_dof_name(&model, ROM_OUTPUTS, name, sizeof name),
                 ROM_STATUS_INDEX_OUT_OF_RANGE, "name 62");
    CHECK_STATUS(rom_dof_name(&model, SIZE_MAX, name, sizeof name), ROM_STATUS_INDEX_OUT_OF_RANGE,
                 "name SIZE_MAX");
    CHECK(name[0] == '\0', "a failed name call left '%s'", name);
    {
        char exact[4] = {'#', '#', '#', '#'};
        CHECK_STATUS(rom_dof_name(&model, 9, exact, 3), ROM_STATUS_BUFFER_TOO_SHORT,
                     "x10 in 3 bytes");
        CHECK(exact[0] == '\0' && exact[3] == '#', "short buffer content / overrun");
        CHECK_STATUS(rom_dof_name(&model, 9, exact, 4), ROM_STATUS_OK, "x10 in 4 bytes");
        CHECK(strcmp(exact, "x10") == 0, "x10 is '%s'", exact);
        CHECK_STATUS(rom_dof_name(&model, 9, exact, 0), ROM_STATUS_BUFFER_TOO_SHORT,
                     "zero-length buffer");
    }
    CHECK_STATUS(rom_dof_name(&model, 0, NULL, 8), ROM_STATUS_NULL_ARGUMENT, "name, NULL buf");
    CHECK_STATUS(rom_dof_name(NULL, 0, name, sizeof name), ROM_STATUS_NULL_ARGUMENT,
                 "name, NULL model");
    free(file.bytes);
}

static void status_texts(void)
{
    static const rom_status all[] = {
        ROM_STATUS_OK,
        ROM_STATUS_NULL_ARGUMENT,
        ROM_STATUS_MISALIGNED_ARGUMENT,
        ROM_STATUS_OVERLAP,
        ROM_STATUS_NOT_INITIALISED,
        ROM_STATUS_STATE_NOT_RESET,
        ROM_STATUS_NON_FINITE_FORCING,
        ROM_STATUS_INDEX_OUT_OF_RANGE,
        ROM_STATUS_BUFFER_TOO_SHORT,
        ROM_STATUS_FILE_MISALIGNED,
        ROM_STATUS_FILE_TOO_LARGE,
        ROM_STATUS_FILE_TRUNCATED,
        ROM_STATUS_FILE_BAD_MAGIC,
        ROM_STATUS_FILE_UNSUPPORTED_VERSION,
        ROM_STATUS_FILE_CRC_MISMATCH,
        ROM_STATUS_FILE_DECODE,
        ROM_STATUS_FILE_MISALIGNED_ARRAY,
        ROM_STATUS_FILE_TRAILING_BYTES,
        ROM_STATUS_FILE_INVALID_DIMENSION,
        ROM_STATUS_FILE_DIMENSION_MISMATCH,
        ROM_STATUS_FILE_BAD_LENGTH,
        ROM_STATUS_FILE_NON_FINITE,
        ROM_STATUS_FILE_NON_POSITIVE_SCALE,
        ROM_STATUS_FILE_OUT_OF_RANGE,
        ROM_STATUS_FILE_UNSUPPORTED_ACTIVATION,
        ROM_STATUS_FILE_BAD_DOF_NAMES,
        ROM_STATUS_FILE_ENCODE,
        ROM_STATUS_FILE_OTHER,
        ROM_STATUS_FILE_PRECISION_NEEDS_VERSION,
        ROM_STATUS_FILE_ACCUMULATOR_OVERFLOW,
        ROM_STATUS_STATE_MODEL_MISMATCH,
        ROM_STATUS_FILE_UNSUPPORTED_PLAY_COUNT,
        ROM_STATUS_STATE_TOO_SMALL,
    };
    const size_t n = sizeof all / sizeof all[0];
    const char *unknown = rom_status_str(-1);
    CHECK(unknown != NULL && strcmp(unknown, "unknown status code") == 0, "text of -1");
    CHECK(rom_status_str(9999) == unknown, "text of 9999");
    for (size_t i = 0; i < n; i++) {
        const char *t = rom_status_str(all[i]);
        CHECK(t != NULL && t != unknown && strlen(t) > 0, "status %d has no text", (int)all[i]);
        for (size_t j = 0; j < i; j++) {
            CHECK(all[i] != all[j], "statuses %zu and %zu share code %d", i, j, (int)all[i]);
            CHECK(strcmp(t, rom_status_str(all[j])) != 0, "statuses %d and %d share a text",
                  (int)all[i], (int)all[j]);
        }
    }
}

int main(int argc, char **argv)
{
    if (argc != 12) {
        fprintf(stderr, "usage: host_test MODEL_F32 MODEL_INT8 FORCING EXPECTED_F32 EXPECTED_INT8 "
                        "MODEL_MIX8 EXPECTED_MIX8 MODEL_MIX32 EXPECTED_MIX32 "
                        "MODEL_INERTIA8 EXPECTED_INERTIA8\n");
        return 2;
    }
    const buffer forcing = read_file(argv[3]);
    CHECK(sizeof(rom_model_t) == ROM_MODEL_BYTES && _Alignof(rom_model_t) == ROM_MODEL_ALIGN,
          "rom_model_t is %zu bytes, aligned %zu", sizeof(rom_model_t), _Alignof(rom_model_t));
    CHECK(sizeof(rom_state_t) == ROM_STATE_BYTES && _Alignof(rom_state_t) == ROM_STATE_ALIGN,
          "rom_state_t is %zu bytes, aligned %zu", sizeof(rom_state_t), _Alignof(rom_state_t));
#if defined(ROM_INFER_STATE_P8)
    CHECK(ROM_STATE_BYTES == ROM_STATE_P8_BYTES && ROM_STATE_P8_BYTES == 816,
          "ROM_INFER_STATE_P8: rom_state_t is %zu bytes", sizeof(rom_state_t));
#else
    CHECK(ROM_STATE_BYTES == ROM_STATE_FULL_BYTES && ROM_STATE_FULL_BYTES == 1200,
          "rom_state_t is %zu bytes", sizeof(rom_state_t));
#endif
    printf("host_test: rom_state_t %zu bytes, rom_model_t %zu bytes\n", sizeof(rom_state_t),
           sizeof(rom_model_t));
    long_run(argv[1], argv[4], &forcing, ROM_PRECISION_F32, "f32 500 s");
    long_run(argv[2], argv[5], &forcing, ROM_PRECISION_INT8, "int8 500 s");
    play_run(argv[6], argv[7], &forcing, 8, "play 8 (mix, envelope) f32 500 s");
    play_run(argv[8], argv[9], &forcing, 32, "play 32 (mix, envelope, 163-term skip) f32 500 s");
    play_run(argv[10], argv[11], &forcing, 8, "play 8 (mix, envelope, inertia) f32 500 s");
    bad_files(argv[1]);
    bad_files(argv[2]);
    bad_calls(argv[1]);
    status_texts();
    free(forcing.bytes);
    printf("host_test: %d passed, %d failed\n", passed, failed);
    return failed == 0 ? 0 : 1;
}
