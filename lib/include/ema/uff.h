/* Universal File Format: datasets 58 (ASCII) and 58b (binary) read and written, 55 (mode shapes)
 * written and read, 15/2411 (nodes) read, others skipped with a note. See docs/uff.md. */
#ifndef EMA_UFF_H
#define EMA_UFF_H

#include <stddef.h>
#include "ema/status.h"
#include "ema/frfset.h"
#include "ema/modes.h"

/* Ordinate data types of dataset 58 record 7 (field 1). */
enum {
    EMA_UFF_REAL_SINGLE = 2,
    EMA_UFF_REAL_DOUBLE = 4,
    EMA_UFF_COMPLEX_SINGLE = 5,
    EMA_UFF_COMPLEX_DOUBLE = 6
};

/* Function types of dataset 58 record 6 (field 1) that ema uses; any other code is kept as read. */
enum {
    EMA_UFF_FN_TIME = 1,
    EMA_UFF_FN_AUTO_SPECTRUM = 2,
    EMA_UFF_FN_CROSS_SPECTRUM = 3,
    EMA_UFF_FN_FRF = 4,
    EMA_UFF_FN_COHERENCE = 6,
    EMA_UFF_FN_PSD = 9
};

/* One axis description of dataset 58, records 8 (abscissa), 9 (ordinate or its numerator),
 * 10 (ordinate denominator) and 11 (z axis). Plain data. */
typedef struct ema_uff_axis {
    int data_type;       /* specific data type: 8 displacement, 11 velocity, 12 acceleration,
                            13 excitation force, 17 time, 18 frequency, 0 unknown, ... */
    int length_exp;      /* length units exponent */
    int force_exp;       /* force units exponent */
    int temp_exp;        /* temperature units exponent */
    char label[48];      /* axis label, trailing blanks removed ("NONE" if unused) */
    char units[48];      /* axis units label, trailing blanks removed; bytes kept as in the file */
} ema_uff_axis;

/* One dataset 58 or 58b: a function at a nodal DOF. Plain data; the arrays are owned by the
 * ema_uff_file it belongs to (or by the caller when building a record to write).
 * Values: y holds n ordinate values, one double each for real data (y[k]) and two for complex
 * data (y[2k] real part, y[2k+1] imaginary part, so a double complex array can be passed as is);
 * single-precision data are widened to double. x holds the n abscissa values for uneven spacing
 * and is NULL for even spacing, where abscissa k is x0 + k dx. */
typedef struct ema_uff_58 {
    char id[5][81];          /* records 1-5, free text, trailing blanks removed, control bytes
                                replaced by blanks, other bytes (UTF-8, Latin-1) kept */
    int function_type;       /* record 6: EMA_UFF_FN_* or any other UFF code */
    int function_id;         /* function identification number */
    int version;             /* version or sequence number */
    int load_case;           /* load case identification number */
    char resp_entity[11];    /* response entity name, trailing blanks removed */
    int resp_node;           /* response node */
    int resp_dir;            /* response direction: 0 scalar, +-1..3 translation, +-4..6 rotation */
    char ref_entity[11];     /* reference entity name */
    int ref_node;            /* reference node */
    int ref_dir;             /* reference direction */
    int ordinate_type;       /* record 7: EMA_UFF_REAL_SINGLE ... EMA_UFF_COMPLEX_DOUBLE */
    int even;                /* 1: even abscissa spacing, 0: uneven (x given) */
    size_t n;                /* number of values (even) or of (x, y) pairs (uneven), >= 1 */
    double x0;               /* first abscissa value (even spacing), abscissa unit. x0 and dx
                                are as record 7 prints them (6 digits) unless ID lines
                                "ema f0_hz=... df_hz=..." agree with them: then those values */
    double dx;               /* abscissa increment (even spacing), abscissa unit */
    double z;                /* z-axis value */
    ema_uff_axis axis[4];    /* records 8-11: abscissa, ordinate numerator, denominator, z */
    double exp_window_tau_s; /* from an ID line "ema exp_window_tau_s=<value>", s; NaN if none */
    int binary;              /* 1 if read from (or to be written as) 58b */
    int big_endian;          /* 58b only: 1 if the values were big endian (reading only) */
    double *x;               /* n abscissa values (uneven spacing), or NULL */
    double *y;               /* n (real) or 2n (complex) ordinate values */
} ema_uff_58;

/* One dataset 55: data at nodes, in ema's use a mode shape. Plain data owned by the file. */
typedef struct ema_uff_55 {
    char id[5][81];          /* records 1-5, as in ema_uff_58 */
    int model_type;          /* record 6: 1 structural, ... */
    int analysis_type;       /* 2 normal mode, 3 complex eigenvalue first order, 7 second order,
                                others as read */
    int data_characteristic; /* 1 scalar, 2 3-DOF translation, 3 6-DOF translation + rotation */
    int specific_type;       /* 8 displacement, 11 velocity, 12 acceleration, ... */
    int data_type;           /* 2 real, 5 complex */
    int n_per_node;          /* values per node (NDV), 1..9 */
    int n_int;               /* record 7: number of integer values (at most 6 kept in ints) */
    int n_real;              /* number of real values in record 8 (at most 12 kept in reals) */
    int ints[6];             /* record 7 integers; for modes ints[0] load case, ints[1] mode number */
    double reals[12];        /* record 8 reals, as read */
    int mode_number;         /* ints[1] (0 if absent) */
    double frequency_hz;     /* normal mode: reals[0]; complex: |lambda| / 2 pi; Hz.
                                Replaced by an ID line "ema frequency_hz=" when present. NaN if
                                the analysis type carries no frequency. */
    double damping_ratio;    /* normal mode: reals[2] (viscous); complex: -Re(lambda) / |lambda|.
                                Replaced by an ID line "ema damping_ratio=" when present; NaN if
                                not given. */
    size_t n_nodes;          /* nodes with data */
    int *node;               /* n_nodes node numbers */
    double *values;          /* n_nodes * n_per_node values (real data) or twice as many
                                (complex, real and imaginary part interleaved), node-major:
                                value j of node i is values[i * n_per_node + j] (real) or
                                values[2 * (i * n_per_node + j)] + i values[... + 1] */
} ema_uff_55;

/* A node of dataset 15 or 2411. */
typedef struct ema_uff_node {
    int label;               /* node label */
    int def_cs;              /* definition coordinate system */
    int disp_cs;             /* displacement coordinate system */
    int color;               /* colour code */
    double xyz[3];           /* coordinates in the definition system, model length unit */
    int dataset;             /* 15 or 2411: where it was read */
} ema_uff_node;

/* A dataset the reader does not interpret. */
typedef struct ema_uff_note {
    int dataset;             /* dataset number (151, 164, 2412, ...) */
    size_t line;             /* line of the dataset number */
    char text[96];           /* "dataset 2412 at line 50: not read (elements)" */
} ema_uff_note;

/* Content of a parsed UFF file. Owns every array; free with ema_uff_file_free(). */
typedef struct ema_uff_file {
    size_t n_58;             /* datasets 58 and 58b, in file order */
    ema_uff_58 *d58;
    size_t n_55;             /* datasets 55, in file order */
    ema_uff_55 *d55;
    size_t n_nodes;          /* nodes of every dataset 15 and 2411, in file order */
    ema_uff_node *nodes;
    size_t n_skipped;        /* datasets not interpreted, one note each */
    ema_uff_note *skipped;
    size_t n_warnings;       /* datasets read although they deviate from the format in a way their
                                data resolve (a 58b byte count that disagrees with record 7 while
                                the values up to the dataset's end match record 7) */
    char warning[352];       /* the first of them ("dataset 58 #1, line 2: ..."), "" if none */
} ema_uff_file;

/* Read a UFF file ("-" is stdin) into memory and parse it.
 * out: receives the new file content; free with ema_uff_file_free(). NULL on failure.
 * Errors name the file, the dataset and the line: "a.uff: dataset 58 #2, line 31: record 12
 * ends after 40 of 64 values".
 * Returns EMA_OK, EMA_EIO, EMA_EFORMAT, EMA_ENOMEM. */
EMA_API ema_status ema_uff_read(const char *path, ema_uff_file **out, ema_error *err);

/* Parse UFF content held in memory (the same as ema_uff_read without the file).
 * name: file name used in error details. data, size: the bytes (not modified; need no
 * terminating NUL). out: as for ema_uff_read. Returns EMA_OK, EMA_EFORMAT, EMA_ENOMEM. */
EMA_API ema_status ema_uff_parse(const char *name, const void *data, size_t size,
                                 ema_uff_file **out, ema_error *err);

/* Release a parsed file and everything it owns; NULL is a no-op. */
EMA_API void ema_uff_file_free(ema_uff_file *file);

/* Write records as datasets 58 (rec[i].binary == 0) or 58b (binary == 1: little endian,
 * IEEE 754, values of the record's ordinate_type width) to path ("-" is stdout), atomically.
 * Fixed-width fields as the format defines them: record 7 3I10,3E13.5; data 4E20.12 (double,
 * even), 6E13.5 (single), 2(E13.5,E20.12) and E13.5,2E20.12 (double, uneven).
 * rec, n: the records (n >= 1); not modified. exp_window_tau_s and big_endian are not used:
 * ID lines are written as given.
 * Returns EMA_OK, EMA_EIO, EMA_EINVAL (NaN or Inf, an unknown ordinate type, a field that does
 * not fit its width). */
EMA_API ema_status ema_uff_write_58(const char *path, const ema_uff_58 *rec, size_t n,
                                    ema_error *err);

/* Read every FRF (dataset 58, function type 4) of a UFF file into one set, with the coherence
 * datasets (function type 6) of the same node pairs when present. All FRFs must share one evenly
 * spaced frequency axis. The exponential-window time constant written by ema_uff_write_frf_set is
 * read back into exp_window_tau_s. Errors name the file, the dataset and the line.
 * Returns EMA_OK, EMA_EIO, EMA_EFORMAT, EMA_ENODATA (no FRF in the file), EMA_EDIM (axes differ),
 * EMA_ENOMEM. */
EMA_API ema_status ema_uff_read_frf_set(const char *path, ema_frf_set **out, ema_error *err);

/* Build an FRF set from the datasets 58 of a parsed file, as ema_uff_read_frf_set does.
 * name: file name used in error details. Returns as ema_uff_read_frf_set (no EMA_EIO). */
EMA_API ema_status ema_uff_frf_set_from_file(const char *name, const ema_uff_file *file,
                                             ema_frf_set **out, ema_error *err);

/* Write a set as one dataset 58 per FRF (function type 4, complex ordinate over frequency in Hz),
 * followed by one coherence dataset 58 (function type 6) per FRF when the set has coherence.
 * binary: 0 for ASCII 58, 1 for 58b (little endian, 8-byte values). Atomic (ema_outfile).
 * Returns EMA_OK, EMA_EIO, EMA_EINVAL (NaN or Inf in the data). */
EMA_API ema_status ema_uff_write_frf_set(const char *path, const ema_frf_set *set, int binary,
                                         ema_error *err);

/* Build a mode set from the datasets 55 of a parsed file: one mode per dataset, in file order.
 * Every dataset must have the same nodes in the same order and the same values per node (else
 * EMA_EDIM naming the dataset). DOFs: each node with each direction slot (1..NDV, or scalar 0 when
 * NDV is 1) that is non-zero in at least one mode; frequency_hz and damping_ratio as the records
 * give them (EMA_EFORMAT when a dataset has no frequency), damping NaN if not given; method "uff".
 * name: file name used in error details. out: the new set (ema_mode_set_free).
 * Returns EMA_OK, EMA_ENODATA (no dataset 55), EMA_EDIM, EMA_EFORMAT, EMA_ENOMEM. */
EMA_API ema_status ema_uff_mode_set_from_file(const char *name, const ema_uff_file *file,
                                              ema_mode_set **out, ema_error *err);

/* Read the datasets 55 of a UFF file into a mode set (ema_uff_read + ema_uff_mode_set_from_file).
 * Returns as those, EMA_EIO when the file cannot be read. */
EMA_API ema_status ema_uff_read_modes(const char *path, ema_mode_set **out, ema_error *err);

/* Write a mode set as datasets 55 (complex modal, one per mode). Atomic.
 * Returns EMA_OK, EMA_EIO, EMA_EINVAL. */
EMA_API ema_status ema_uff_write_modes(const char *path, const ema_mode_set *set, ema_error *err);

#endif
