/**
 * @file fmi2guard.c
 * @brief FMI 2.0 co-simulation guard in front of pythonfmu 0.7's binary.
 *
 * pythonfmu 0.7 maps every Python exception to fmi2Fatal and then releases the slave's
 * Python objects without clearing its pointers: the next call on that instance is a
 * use-after-free.  It has no state machine either.  Its C++ sources are not on PyPI, so
 * instead of patching it this shim *is* the FMU's binary
 * (binaries/linux64/Gearcore<Kind>.so) and forwards to pythonfmu's real binary, shipped as
 * resources/pythonfmu-export.so, only the calls that are legal and well formed:
 *
 *  - the FMI 2.0 co-simulation state machine (standard, section 4.2.4): a call in a state
 *    that does not allow it returns fmi2Error with a logged line; the state is unchanged;
 *  - every get/set is checked against the variable table resources/guard.txt (written by
 *    gearcore/fmi/build.py from the modelDescription.xml it generates): unknown value
 *    reference, wrong type, set of an output, of a fixed parameter after initialisation,
 *    NULL arrays, non-finite Reals -> fmi2Error, not forwarded;
 *  - Real, Integer and Boolean values are served from memory the shim shares with the slave,
 *    and the steps of slaves whose step changes nothing are answered here, without entering
 *    Python (see "values without Python" below);
 *  - the GUID is checked at fmi2Instantiate (a wrong one gives NULL);
 *  - after the inner binary returns fmi2Fatal the instance is dead: every later call but
 *    fmi2FreeInstance returns fmi2Error without touching pythonfmu, and fmi2FreeInstance
 *    frees only this shim's struct (a leak rather than a crash);
 *  - FMU states are handles issued by the shim, valid for every live instance of the same FMU
 *    (a master may restore one instance's state into another); foreign or freed handles, and
 *    those of a freed or dead instance, are refused; serialized states are framed
 *    ("GCSTATE1", payload length, FNV-1a-64 of the payload) so corrupted bytes are refused
 *    before they reach Python.
 *
 * The shim never returns fmi2Fatal: an inner Fatal is reported as fmi2Error (the instance
 * is then dead), so a legal call sequence cannot end the host's simulation with Fatal.
 *
 * Plain C99 + POSIX (dlopen, pthread; RTLD_DEFAULT and __thread from GNU).  The FMI 2.0 types are declared below from the
 * standard (fmi2TypesPlatform.h / fmi2FunctionTypes.h), so no header is needed.  Built as a
 * setuptools Extension (setup.py) only to get it compiled at install time; it is never
 * imported by Python.
 */
#define _GNU_SOURCE /* RTLD_DEFAULT */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- FMI 2.0 types (fmi2TypesPlatform.h, fmi2FunctionTypes.h) ---------------------- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define EXPORT __attribute__((visibility("default")))

/* ---- the inner (pythonfmu) binary ------------------------------------------------- */
/** The pythonfmu functions the shim forwards to (looked up once per binary). */
typedef struct {
    fmi2Component (*Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                 const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
    void (*FreeInstance)(fmi2Component);
    fmi2Status (*SetDebugLogging)(fmi2Component, fmi2Boolean, size_t, const fmi2String[]);
    fmi2Status (*SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real);
    fmi2Status (*EnterInitializationMode)(fmi2Component);
    fmi2Status (*ExitInitializationMode)(fmi2Component);
    fmi2Status (*Terminate)(fmi2Component);
    fmi2Status (*Reset)(fmi2Component);
    fmi2Status (*GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
    fmi2Status (*GetInteger)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Integer[]);
    fmi2Status (*GetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Boolean[]);
    fmi2Status (*GetString)(fmi2Component, const fmi2ValueReference[], size_t, fmi2String[]);
    fmi2Status (*SetReal)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Real[]);
    fmi2Status (*SetInteger)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Integer[]);
    fmi2Status (*SetBoolean)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2Boolean[]);
    fmi2Status (*SetString)(fmi2Component, const fmi2ValueReference[], size_t, const fmi2String[]);
    fmi2Status (*GetFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*SetFMUstate)(fmi2Component, fmi2FMUstate);
    fmi2Status (*FreeFMUstate)(fmi2Component, fmi2FMUstate *);
    fmi2Status (*SerializedFMUstateSize)(fmi2Component, fmi2FMUstate, size_t *);
    fmi2Status (*SerializeFMUstate)(fmi2Component, fmi2FMUstate, fmi2Byte[], size_t);
    fmi2Status (*DeSerializeFMUstate)(fmi2Component, const fmi2Byte[], size_t, fmi2FMUstate *);
    fmi2Status (*DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
} Inner;

enum { T_REAL, T_INTEGER, T_BOOLEAN, T_STRING };
enum { C_PARAMETER, C_CALCULATED, C_INPUT, C_OUTPUT, C_LOCAL, C_INDEPENDENT };
enum { V_CONSTANT, V_FIXED, V_TUNABLE, V_DISCRETE, V_CONTINUOUS };

/** One row of resources/guard.txt. */
typedef struct {
    int present;
    int type, causality, variability;
    char *name;
} Var;

/**
 * A loaded FMU: its resource folder, pythonfmu's binary and the variable table.  One per
 * resource folder and process, never freed: pythonfmu cannot be unloaded safely (it has
 * started threads and Python objects that point into it), so it is never dlclose'd.
 */
typedef struct Module {
    char *resdir;
    void *dl;
    Inner fn;
    char *guid;
    struct Handle *handles; /* the FMU states of all its instances (under lock) */
    Var *vars;      /* indexed by value reference */
    size_t nvars;   /* highest value reference + 1 */
    void (*finalize)(void); /* pythonfmu's finalizePythonInterpreter (see release_python_states) */
    int finalized;
    struct Module *next;
} Module;

/** Call states of FMI 2.0 co-simulation (section 4.2.4); DEAD: after an inner fmi2Fatal.
 *  STEP_FAILED is in the tables as the standard has it but never entered (fmi2DoStep). */
typedef enum { INSTANTIATED, INIT_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE, DEAD } State;
static const char *const STATE_NAMES[] = {"instantiated", "initializationMode", "stepComplete",
                                          "stepFailed", "terminated", "error",
                                          "fatal (the FMU failed; only fmi2FreeInstance is allowed)"};
#define B(s) (1u << (s))
#define ANY_BUT_DEAD (B(INSTANTIATED) | B(INIT_MODE) | B(STEP_COMPLETE) | B(STEP_FAILED) | B(TERMINATED) | B(ERROR_STATE))
#define GET_STATES (B(INIT_MODE) | B(STEP_COMPLETE) | B(STEP_FAILED) | B(TERMINATED) | B(ERROR_STATE))
#define SET_STATES (B(INSTANTIATED) | B(INIT_MODE) | B(STEP_COMPLETE))
#define FMUSTATE_STATES (B(INSTANTIATED) | B(INIT_MODE) | B(STEP_COMPLETE) | B(STEP_FAILED) | B(TERMINATED))
#define STATUS_STATES (B(STEP_COMPLETE) | B(STEP_FAILED) | B(TERMINATED))
#define NO_STATE (-1)

/** An FMU state issued by the shim: the inner state, the call state it was taken in, and
 *  the instance that made it (its states are freed with it). */
typedef struct Handle {
    uintptr_t id;       /* what the host holds (see new_id) */
    fmi2FMUstate inner;
    int state; /* State at fmi2GetFMUstate, NO_STATE for a deserialized one */
    struct Instance *owner;
    struct Handle *next;
} Handle;

/** A body's compiled communication step (gearcore.dynamics.port_entry): its argument is the
 *  step's block, whose first int64 it sets to the kernel's code + 1 (PORT_OK + 1 = 1); it
 *  stays 0 if the function failed. */
typedef int64_t (*FastStep)(int64_t);
#define FAST_SLOTS 4
#define FAST_OK 1
#define FAST_LAST 4 /* PORT_NONFINITE + 1: the codes the slave takes over */

/**
 * The values the host gets and sets, shared with the slave (see "values without Python"
 * below): a 128-byte header, then per value reference real[n], lo[n], hi[n] (doubles),
 * ival[n] (int32: Integer and Boolean), fed[n] and type[n] (bytes).  The layout is the
 * slave's too (gearcore.fmi.framework.slave.SharedValues); the flags are plain ints, one instance's calls being
 * sequential (FMI 2.0) and the slave running only inside a call the shim forwards.
 */
typedef struct {
    char magic[8];     /* SHARE_MAGIC */
    uint32_t nvars;    /* value references 0 .. nvars - 1 */
    uint32_t header;   /* bytes before real[] */
    int32_t bound;     /* slave: it reads its inputs from and writes its outputs to the block */
    int32_t stepless;  /* slave: its step changes nothing and needs no Python */
    int32_t failed;    /* slave: it refuses every step (it must say why: forwarded) */
    int32_t unchecked; /* shim: an input outside its range or a parameter was set; slave: checked */
    int32_t stale;     /* shim: an input changed since the slave computed its fed outputs */
    int32_t ran;       /* shim: this forwarded fmi2DoStep's compiled step already ran: its code + 1 */
    int32_t nfast;     /* slave: compiled steps armed in fast_h, fast_arg (0: none) */
    int32_t spare;
    uint64_t fast_fn;  /* slave: the FastStep's address */
    double fast_h[FAST_SLOTS];    /* slave: the step sizes armed, as the host passes them */
    uint64_t fast_arg[FAST_SLOTS]; /* slave: their blocks */
    uint64_t spare2;
} Shared;
#define SHARE_MAGIC "GCSHARE2"
#define SHARE_HEADER 128u
typedef char share_header_is_128_bytes[sizeof(Shared) == SHARE_HEADER ? 1 : -1];

#define INSTANCE_MAGIC 0x47434731u /* "GCG1" */

/** The shim's instance: its own bookkeeping, per instance (no shared mutable state). */
typedef struct Instance {
    unsigned magic;
    uintptr_t id;  /* the fmi2Component the host holds (see new_id) */
    unsigned errors; /* messages pythonfmu logged at fmi2Error or worse (relay_log) */
    State state;
    fmi2Component inner;
    Module *mod;
    const fmi2CallbackFunctions *cb;
    char *name;
    fmi2Real time; /* end of the last successful step (fmi2LastSuccessfulTime) */
    int discarded; /* the last step was refused: fmi2Terminated reports it (see fmi2DoStep) */
    fmi2Boolean logging_on;        /* the host's debug logging (fmi2Instantiate, fmi2SetDebugLogging) */
    fmi2CallbackFunctions *relay;  /* what pythonfmu gets: its logs go through relay_log */
    Shared *sh;         /* the shared values (NULL: out of memory, every call forwarded) */
    double *real, *lo, *hi;
    int32_t *ival;
    unsigned char *fed;
    struct Instance *next;
} Instance;

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER; /* guards modules, instances, handles */
static Module *modules;
static Instance *instances; /* live instances: a freed or foreign pointer is refused */
static uintptr_t last_id;   /* under lock */

/**
 * A handle for the host (an fmi2Component or fmi2FMUstate), never given out twice in the
 * process.  The host gets this number, not the struct's address: malloc reuses the address
 * of a freed struct, so a stale handle of a freed instance or state would otherwise name a
 * newer live one (a host's double fmi2FreeInstance would free it).  Odd, so it never equals
 * the address of anything malloc returned (a foreign pointer never matches); called under lock.
 */
static uintptr_t new_id(void) {
    last_id += 2;
    return last_id | 1u;
}

/* ---- logging ---------------------------------------------------------------------- */
/**
 * Log one refusal through the host's logger (status fmi2Error, category logStatusError).
 * The message is passed as the format string with no arguments, after turning '%' into
 * '?': hosts that format it (FMPy's logger proxy) and hosts that print it as it is (a
 * plain ctypes callback) then show the same text.
 */
static void say(const fmi2CallbackFunctions *cb, fmi2String name, fmi2Status status, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
static void say(const fmi2CallbackFunctions *cb, fmi2String name, fmi2Status status, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (char *p = msg; *p; ++p)
        if (*p == '%' || *p == '\n') *p = *p == '%' ? '?' : ' ';
    if (getenv("GEARCOSIM_FMI_TRACE")) fprintf(stderr, "fmi2guard: %s\n", msg); /* hosts that drop logs */
    if (!cb || !cb->logger) return;
    cb->logger(cb->componentEnvironment, name ? name : "?", status,
               status == fmi2Error ? "logStatusError" : "logStatusWarning", msg);
}
#define REFUSE(inst, ...) (say((inst)->cb, (inst)->name, fmi2Error, __VA_ARGS__), fmi2Error)

/**
 * pythonfmu's logger: it runs with logging on, and this passes its warnings and errors to the
 * host always and its other messages only while the host has debug logging on.  pythonfmu
 * drops every message when logging is off, and FMI 2.0's loggingOn switches debug logging,
 * not the report of why a call failed.
 */
static Instance *live(fmi2Component c);
static void relay_log(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                      fmi2String category, fmi2String text, ...) {
    Instance *i = live(env); /* a message for a freed instance goes nowhere */
    char msg[2048];
    if (!i) return;
    /* pythonfmu passes the slave's message as it is, and it holds instance names and String
     * values the host chose: read as data, never as a format (a '%s' in it would make
     * vsnprintf read arguments that are not there) */
    if (status >= fmi2Error) ++i->errors; /* see calls_logging_errors */
    if (!i->cb || !i->cb->logger || (status == fmi2OK && !i->logging_on)) return;
    snprintf(msg, sizeof msg, "%s", text ? text : "");
    for (char *p = msg; *p; ++p)
        if (*p == '%') *p = '?';
    i->cb->logger(i->cb->componentEnvironment, name, status, category, msg);
}

/* ---- loading the FMU's resources ---------------------------------------------------- */
/** Path of a file:// URI (percent-decoded, trailing slashes removed); NULL if not one. */
static char *uri_to_path(const char *uri) {
    const char *p;
    char *out, *q;
    if (!uri) return NULL;
    if (strncmp(uri, "file://", 7) == 0) {
        p = uri + 7;
        if (strncmp(p, "localhost/", 10) == 0) p += 9;
        if (*p != '/') return NULL; /* file://host/... is not local */
    } else if (strncmp(uri, "file:/", 6) == 0) {
        p = uri + 5;
    } else {
        return NULL;
    }
    out = q = malloc(strlen(p) + 1);
    if (!out) return NULL;
    for (; *p; ++p) {
        unsigned hi, lo;
        if (*p == '%' && p[1] && p[2] && sscanf(p + 1, "%1x%1x", &hi, &lo) == 2) {
            *q++ = (char)(hi * 16 + lo);
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = 0;
    while (q > out + 1 && q[-1] == '/') *--q = 0;
    return out;
}

/** The length of s if it is well-formed UTF-8 (no overlong forms, surrogates or code points
 *  above U+10FFFF) of at most max bytes; -1 otherwise.  pythonfmu decodes every string as
 *  UTF-8 and an undecodable one is a Python exception, fmi2Fatal: refused before it. */
static long utf8_length(const char *s, size_t max) {
    const unsigned char *p = (const unsigned char *)s;
    size_t n = 0;
    while (p[n]) {
        unsigned c = p[n], len, cp;
        if (n >= max) return -1;
        if (c < 0x80) { ++n; continue; }
        if (c >= 0xC2 && c <= 0xDF) len = 2, cp = c & 0x1F;
        else if (c >= 0xE0 && c <= 0xEF) len = 3, cp = c & 0x0F;
        else if (c >= 0xF0 && c <= 0xF4) len = 4, cp = c & 0x07;
        else return -1;
        for (unsigned k = 1; k < len; ++k) {
            if ((p[n + k] & 0xC0) != 0x80) return -1;
            cp = (cp << 6) | (p[n + k] & 0x3F);
        }
        if ((len == 3 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) || (len == 4 && (cp < 0x10000 || cp > 0x10FFFF)))
            return -1;
        n += len;
    }
    return n <= max ? (long)n : -1;
}
#define MAX_NAME 1024    /* bytes of an instance name */
#define MAX_STRING 4096  /* bytes of a String value: the longest choice word is 15 */

static int lookup(const char *const *names, int n, const char *word) {
    for (int i = 0; i < n; ++i)
        if (strcmp(names[i], word) == 0) return i;
    return -1;
}

/**
 * Read resources/guard.txt: the GUID, then "vr type causality variability name" per line.
 * Returns NULL after writing the reason into err.
 */
static Module *read_table(const char *resdir, char *err, size_t errlen) {
    static const char *const types[] = {"Real", "Integer", "Boolean", "String"};
    static const char *const causalities[] = {"parameter", "calculatedParameter", "input", "output",
                                              "local", "independent"};
    static const char *const variabilities[] = {"constant", "fixed", "tunable", "discrete", "continuous"};
    char path[4096], line[1024];
    Module *m;
    FILE *f;
    snprintf(path, sizeof path, "%s/guard.txt", resdir);
    f = fopen(path, "r");
    if (!f) {
        snprintf(err, errlen, "cannot read %s (the FMU's variable table)", path);
        return NULL;
    }
    m = calloc(1, sizeof *m);
    if (!m || !fgets(line, sizeof line, f)) goto bad;
    line[strcspn(line, "\r\n")] = 0;
    m->guid = strdup(line);
    while (fgets(line, sizeof line, f)) {
        unsigned long vr;
        char type[32], caus[32], var[32], name[512];
        int t, c, v;
        line[strcspn(line, "\r\n")] = 0;
        if (!*line) continue;
        if (sscanf(line, "%lu %31s %31s %31s %511s", &vr, type, caus, var, name) != 5 || vr > 1000000 ||
            (t = lookup(types, 4, type)) < 0 || (c = lookup(causalities, 6, caus)) < 0 ||
            (v = lookup(variabilities, 5, var)) < 0)
            goto bad;
        if (vr >= m->nvars) {
            Var *grown = realloc(m->vars, (vr + 1) * sizeof *grown);
            if (!grown) goto bad;
            memset(grown + m->nvars, 0, (vr + 1 - m->nvars) * sizeof *grown);
            m->vars = grown;
            m->nvars = vr + 1;
        }
        m->vars[vr] = (Var){1, t, c, v, strdup(name)};
    }
    fclose(f);
    return m;
bad:
    fclose(f);
    snprintf(err, errlen, "%s is malformed", path);
    if (m) {
        for (size_t i = 0; i < m->nvars; ++i) free(m->vars[i].name);
        free(m->vars);
        free(m->guid);
        free(m);
    }
    return NULL;
}

/*
 * The abort at exit ("corrupted double-linked list" in OpenBLAS's thread
 * shutdown): pythonfmu 0.7 (src/pythonfmu/PySlaveInstance.cpp) keeps its interpreter helper
 * in a namespace-scope `std::shared_ptr<PyState> pyState` and also resets it from an
 * `__attribute__((destructor))` (onLibraryUnload -> finalizePythonInterpreter: pyState =
 * nullptr).  At process exit glibc runs the C++ static destructors of a library that is
 * still loaded from exit()'s handler list (__cxa_atexit), *before* _dl_fini runs the
 * library's .fini_array.  So ~shared_ptr releases the PyState first (the 0x90-byte
 * make_shared block is freed, the pointer is left as it was), then finalizePythonInterpreter
 * swaps the dangling pointer out and releases it again: an atomic decrement of the freed
 * block's use count (bytes 8-11, where malloc keeps the free-list link `bk`).  With one FMU
 * kind the block sits in the tcache and the decrement only spoils its key; with several
 * kinds (one pythonfmu binary each, each with its own pyState) the blocks go to the small
 * bins and the next unlink there (OpenBLAS freeing thread stacks in its destructor) finds
 * the list broken and aborts.  Fix without touching pythonfmu: after loading each binary the
 * shim registers an exit handler (so it runs before that binary's static destructor, exit
 * handlers being last-in first-out) that calls the binary's exported
 * finalizePythonInterpreter once: the PyState is released there and the pointer nulled, and
 * both later releases then see nullptr and do nothing.  The effect is otherwise the same as
 * pythonfmu's own (the same ~PyState, at the same stage of exit).  pythonfmu is never
 * dlclose'd by the shim, so its dlclose order (fini_array before __cxa_finalize, which is
 * safe) never applies.
 */
static void release_python_states(void) {
    for (;;) {
        Module *m;
        pthread_mutex_lock(&lock);
        for (m = modules; m && (m->finalized || !m->finalize); m = m->next) {
        }
        if (m) m->finalized = 1;
        pthread_mutex_unlock(&lock);
        if (!m) return;
        m->finalize(); /* outside the lock: ~PyState joins pythonfmu's helper thread */
    }
}

/* pyruntime.c: a running Python for pythonfmu's binary, started here in a host without one */
int gc_python_runtime(const char *resdir, char *err, size_t errlen);

/** The Module of a resource folder: loaded at its first instantiation in the process. */
static Module *module_for(const char *resdir, char *err, size_t errlen) {
    Module *m;
    char path[4096];
    pthread_mutex_lock(&lock);
    for (m = modules; m; m = m->next)
        if (strcmp(m->resdir, resdir) == 0) goto done;
    m = read_table(resdir, err, errlen);
    if (!m) goto done;
    if (!gc_python_runtime(resdir, err, errlen)) {
        m = NULL; /* the table leaks once per failed folder, as below */
        goto done;
    }
    snprintf(path, sizeof path, "%s/pythonfmu-export.so", resdir);
    /* RTLD_LOCAL: pythonfmu's fmi2* symbols must not interpose on the shim's own. */
    m->dl = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!m->dl) {
        snprintf(err, errlen, "cannot load %s: %s", path, dlerror());
        m = NULL; /* the table leaks once per failed folder: rare, and keeps this short */
        goto done;
    }
#define SYM(f)                                                                    \
    if (!(*(void **)&m->fn.f = dlsym(m->dl, "fmi2" #f))) {                        \
        snprintf(err, errlen, "%s has no fmi2" #f, path);                         \
        m = NULL;                                                                 \
        goto done;                                                                \
    }
    SYM(Instantiate) SYM(FreeInstance) SYM(SetDebugLogging) SYM(SetupExperiment)
    SYM(EnterInitializationMode) SYM(ExitInitializationMode) SYM(Terminate) SYM(Reset)
    SYM(GetReal) SYM(GetInteger) SYM(GetBoolean) SYM(GetString) SYM(SetReal) SYM(SetInteger)
    SYM(SetBoolean) SYM(SetString) SYM(GetFMUstate) SYM(SetFMUstate) SYM(FreeFMUstate)
    SYM(SerializedFMUstateSize) SYM(SerializeFMUstate) SYM(DeSerializeFMUstate) SYM(DoStep)
#undef SYM
    *(void **)&m->finalize = dlsym(m->dl, "finalizePythonInterpreter"); /* absent: nothing to do */
    m->resdir = strdup(resdir);
    m->next = modules;
    modules = m;
    /* registered after this dlopen, hence run before this binary's static destructors; every
     * registration releases all modules not yet released (see release_python_states) */
    if (m->finalize) (void)atexit(release_python_states);
done:
    pthread_mutex_unlock(&lock);
    return m;
}

/* ---- instances -------------------------------------------------------------------- */
/** The shim instance behind c, or NULL when c is not a live instance of this binary. */
static Instance *live(fmi2Component c) {
    Instance *i;
    pthread_mutex_lock(&lock);
    for (i = instances; i && i->id != (uintptr_t)c; i = i->next) {
    }
    pthread_mutex_unlock(&lock);
    return i && i->magic == INSTANCE_MAGIC ? i : NULL;
}

/* ---- a lasting Python thread state for the host's threads -------------------------- */
/*
 * pythonfmu wraps every call in PyGILState_Ensure / PyGILState_Release.  On a thread Python
 * did not create (libcosim's and ecos' worker pools, a C host) there is no thread state, so
 * each call creates one and deletes it again: a PyThreadState allocation, a gettid and an
 * mmap + munmap of its frame stack per fmi2 call (33 calls per communication step of
 * two_stage_spur in libcosim, about half of its wall time).  Before forwarding, the shim
 * therefore gives such a thread one thread state that lasts as long as the thread
 * (PyGILState_Ensure, then PyEval_SaveThread to release the GIL again): pythonfmu's Ensure
 * then only takes the GIL and its Release only drops it.  Threads that have a thread state
 * already (a Python host's own threads) are left alone.  The state is not deleted when the
 * thread ends (deleting needs the GIL, which a host holding it while it joins its pool
 * would deadlock on), so a thread-local destructor only queues it (no GIL needed), and the
 * next call into the shim from any thread clears and deletes the queued states under the
 * GIL: a host that steps from a new thread each time keeps at most the states of threads
 * that ended since its last call.  The Python C API is looked up in the process (pythonfmu
 * uses the same symbols), never linked: without it (no Python loaded yet) nothing happens.
 */
static struct {
    int (*IsInitialized)(void);
    void *(*GetThisThreadState)(void);
    int (*Ensure)(void);
    void *(*SaveThread)(void);
    void (*Release)(int);
    void (*Clear)(void *);
    void (*Delete)(void *);
    int ok;
    /* for offer_shared: the slave's constructor finds its block in sys._gearcosim_shared */
    void *(*SysGet)(const char *);
    int (*SysSet)(const char *, void *);
    void *(*DictNew)(void);
    int (*DictSet)(void *, void *, void *);
    int (*DictDel)(void *, void *);
    void *(*FromPtr)(void *);
    void *(*FromULL)(unsigned long long);
    void (*DecRef)(void *);
    void (*ErrClear)(void);
    int api;
} py;
static pthread_once_t py_once = PTHREAD_ONCE_INIT;
static __thread int py_kept; /* this thread has a lasting thread state, or needs none */
static pthread_key_t py_key; /* this thread's lasting state, for its destructor */

/** Thread states of host threads that ended, to be deleted by the next call (under lock). */
typedef struct Ended {
    void *tstate;
    struct Ended *next;
} Ended;
static Ended *ended;

static void thread_ended(void *tstate) { /* at the thread's exit: no GIL, so only queued */
    Ended *e = malloc(sizeof *e);
    if (!e) return; /* a leak of one state rather than a failure at thread exit */
    e->tstate = tstate;
    pthread_mutex_lock(&lock);
    e->next = ended;
    ended = e;
    pthread_mutex_unlock(&lock);
}

/** Delete the queued states; on a thread that has its own state (keep_python_thread). */
static void delete_ended(void) {
    Ended *e, *next;
    if (!__atomic_load_n(&ended, __ATOMIC_ACQUIRE)) return;
    pthread_mutex_lock(&lock);
    e = ended;
    ended = NULL;
    pthread_mutex_unlock(&lock);
    if (!e) return;
    if (!py.IsInitialized()) { /* the interpreter is gone and its states with it */
        for (; e; e = next) next = e->next, free(e);
        return;
    }
    int g = py.Ensure();
    for (; e; e = next) {
        next = e->next;
        py.Clear(e->tstate);  /* needs the GIL */
        py.Delete(e->tstate); /* of a thread that has ended: never the current one */
        free(e);
    }
    py.Release(g);
}

static void py_resolve(void) {
    *(void **)&py.IsInitialized = dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    *(void **)&py.GetThisThreadState = dlsym(RTLD_DEFAULT, "PyGILState_GetThisThreadState");
    *(void **)&py.Ensure = dlsym(RTLD_DEFAULT, "PyGILState_Ensure");
    *(void **)&py.SaveThread = dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    *(void **)&py.Release = dlsym(RTLD_DEFAULT, "PyGILState_Release");
    *(void **)&py.Clear = dlsym(RTLD_DEFAULT, "PyThreadState_Clear");
    *(void **)&py.Delete = dlsym(RTLD_DEFAULT, "PyThreadState_Delete");
    *(void **)&py.SysGet = dlsym(RTLD_DEFAULT, "PySys_GetObject");
    *(void **)&py.SysSet = dlsym(RTLD_DEFAULT, "PySys_SetObject");
    *(void **)&py.DictNew = dlsym(RTLD_DEFAULT, "PyDict_New");
    *(void **)&py.DictSet = dlsym(RTLD_DEFAULT, "PyDict_SetItem");
    *(void **)&py.DictDel = dlsym(RTLD_DEFAULT, "PyDict_DelItem");
    *(void **)&py.FromPtr = dlsym(RTLD_DEFAULT, "PyLong_FromVoidPtr");
    *(void **)&py.FromULL = dlsym(RTLD_DEFAULT, "PyLong_FromUnsignedLongLong");
    *(void **)&py.DecRef = dlsym(RTLD_DEFAULT, "Py_DecRef");
    *(void **)&py.ErrClear = dlsym(RTLD_DEFAULT, "PyErr_Clear");
    py.api = py.IsInitialized && py.Ensure && py.Release && py.SysGet && py.SysSet && py.DictNew &&
             py.DictSet && py.DictDel && py.FromPtr && py.FromULL && py.DecRef && py.ErrClear;
    py.ok = py.IsInitialized && py.GetThisThreadState && py.Ensure && py.SaveThread && py.Release &&
            py.Clear && py.Delete && pthread_key_create(&py_key, thread_ended) == 0 &&
            !getenv("GEARCOSIM_FMI_NO_THREAD_STATE");
}

static void keep_python_thread(void) {
    if (py_kept) {
        delete_ended();
        return;
    }
    pthread_once(&py_once, py_resolve);
    if (!py.ok || !py.IsInitialized()) return; /* before pythonfmu started Python: next call */
    if (py.GetThisThreadState()) {             /* a Python thread, or one that has its state */
        py_kept = 2;
        return;
    }
    py_kept = 1;
    (void)py.Ensure(); /* creates this thread's state and takes the GIL */
    (void)pthread_setspecific(py_key, py.GetThisThreadState());
    (void)py.SaveThread(); /* releases the GIL; the state stays (counter 1) */
    delete_ended();
}

/* ---- values without Python ---------------------------------------------------------- */
/*
 * pythonfmu enters Python for every call (the GIL, a C++ -> Python call, argument lists):
 * several microseconds each, and a host makes ~33 value calls per communication step of
 * two_stage_spur.  The shim therefore keeps every Real, Integer and Boolean value of an
 * instance in a block it shares with the slave (Shared): fmi2Get* and fmi2Set* are served
 * from it with the same checks as before, and the slave reads its inputs from it when a
 * step (or initialization, or a state capture) enters Python and writes its outputs back
 * before returning.  Forwarded still: Strings; a get of an output that follows the inputs
 * (a compliance's force, "fed") after an input changed (the slave computes it when read, as
 * before); every call while the slave has not bound the block.  fmi2DoStep of a slave whose
 * step needs no Python (stepless: the Shaft and Bearing, whose outputs follow the inputs
 * when read) is answered here unless the slave failed or an input lies outside its
 * declared range [lo, hi] (or a parameter changed): those go to the slave, which refuses
 * the step with its message, as before.  So is a body's (Motor, Load, GearMesh) once the
 * slave armed a compiled step for that step size (fast_fn, fast_h, fast_arg: numba
 * machine code that reads the inputs from the block, steps, writes the outputs, and keeps
 * the model's time in the model's own memory): it runs here, in the host's thread, without
 * the GIL, and only what it cannot settle (another coupling stiffness, a diverged step, a
 * non-finite output) goes to the slave, told the code in `ran` so it does not step twice.
 * The slave arms it only after a step of that size went through its checks, and disarms it
 * (nfast = 0) before anything could free the memory the blocks point to.  FMU states need nothing of their own: the slave's
 * state holds every value, and it reads the block before capturing one and writes it after
 * applying one (a refused state writes nothing: the instance is unchanged).
 *
 * The slave's constructor finds its block under its thread's id in the dict
 * sys._gearcosim_shared, put there by the shim around the inner fmi2Instantiate (and
 * fmi2Reset, which makes a new slave object), so concurrent instantiations on other threads
 * (of other kinds, other copies of the binary) never mix theirs up.
 */
static int offer_shared(Shared *b, int offer) {
    void *table, *key, *val;
    int ok = 0;
    pthread_once(&py_once, py_resolve);
    /* GEARCOSIM_FMI_NO_SHARED=1: every value call forwarded, as before (to compare and measure) */
    if (!py.api || !py.IsInitialized() || (offer && getenv("GEARCOSIM_FMI_NO_SHARED"))) return 0;
    int g = py.Ensure();
    table = py.SysGet("_gearcosim_shared"); /* borrowed */
    if (!table && offer) {
        void *fresh = py.DictNew();
        if (fresh && py.SysSet("_gearcosim_shared", fresh) == 0) table = py.SysGet("_gearcosim_shared");
        if (fresh) py.DecRef(fresh);
    }
    key = py.FromULL((unsigned long long)pthread_self());
    if (table && key) {
        if (offer) {
            val = py.FromPtr(b);
            ok = val && py.DictSet(table, key, val) == 0;
            if (val) py.DecRef(val);
        } else if (py.DictDel(table, key) != 0) {
            py.ErrClear(); /* the slave took it: nothing left to withdraw */
        }
    }
    if (key) py.DecRef(key);
    py.ErrClear();
    py.Release(g);
    return ok;
}

/** A new block for an instance of m: types from the table, values 0, open ranges. */
static int share_new(Instance *i, const Module *m) {
    size_t n = m->nvars;
    Shared *b = calloc(1, SHARE_HEADER + n * 30 + 8);
    if (!b) return 0;
    memcpy(b->magic, SHARE_MAGIC, 8);
    b->nvars = (uint32_t)n;
    b->header = SHARE_HEADER;
    i->sh = b;
    i->real = (double *)((char *)b + SHARE_HEADER);
    i->lo = i->real + n;
    i->hi = i->lo + n;
    i->ival = (int32_t *)(i->hi + n);
    i->fed = (unsigned char *)(i->ival + n);
    for (size_t k = 0; k < n; ++k) {
        i->lo[k] = -HUGE_VAL;
        i->hi[k] = HUGE_VAL;
        i->fed[n + k] = m->vars[k].present ? (unsigned char)m->vars[k].type : 255u; /* type[] */
    }
    return 1;
}

/** Whether the slave serves this instance's values through the block. */
#define SHARED(i) ((i)->sh && (i)->sh->bound)

/**
 * Check that `call` is allowed in the instance's state; log and refuse otherwise.
 * Returns the instance or NULL (then the caller returns fmi2Error).
 */
static Instance *enter(fmi2Component c, const char *call, unsigned allowed) {
    Instance *i = live(c);
    keep_python_thread();
    if (!i) { /* not ours, or freed already: nothing to log through */
        if (getenv("GEARCOSIM_FMI_TRACE")) fprintf(stderr, "fmi2guard: %s: %p is not a live instance\n", call, c);
        return NULL;
    }
    if (!(allowed & B(i->state))) {
        say(i->cb, i->name, fmi2Error, "%s: %s is not allowed in state %s (FMI 2.0 co-simulation state "
            "machine); refused", i->name, call, STATE_NAMES[i->state]);
        return NULL;
    }
    return i;
}

/** Take the FMU states owned by instance i out of its module's list; returns them. */
static Handle *unlink_handles(Instance *i) {
    Handle **p, *mine = NULL, *h;
    pthread_mutex_lock(&lock);
    for (p = &i->mod->handles; (h = *p);) {
        if (h->owner == i) {
            *p = h->next;
            h->next = mine;
            mine = h;
        } else {
            p = &h->next;
        }
    }
    pthread_mutex_unlock(&lock);
    return mine;
}

/**
 * Account for an inner status.  fmi2Fatal (or anything unknown) kills the instance:
 * pythonfmu has released its Python objects, so it is never called again; reported as
 * fmi2Error.  fmi2Error enters the error state of the standard.
 */
static fmi2Status inner_status(Instance *i, const char *call, fmi2Status s) {
    if (s == fmi2OK || s == fmi2Warning || s == fmi2Discard) return s;
    if (s == fmi2Error) {
        i->state = ERROR_STATE;
        return fmi2Error;
    }
    i->state = DEAD;
    unlink_handles(i); /* pythonfmu may have released them with the instance: leaked, never used */
    say(i->cb, i->name, fmi2Error, "%s: %s failed inside pythonfmu (status %d): the instance is dead; "
        "every further call but fmi2FreeInstance is refused", i->name, call, (int)s);
    return fmi2Error;
}

#define ENTER(call, allowed)                              \
    Instance *i = enter(c, call, allowed);                \
    if (!i) return fmi2Error

/* ---- life cycle --------------------------------------------------------------------- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                                     const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                     fmi2Boolean loggingOn) {
    char err[4600];
    char *resdir;
    Module *m;
    Instance *i;
    fmi2Component inner;
    if (!cb || !cb->logger) return NULL; /* FMI 2.0: the logger is mandatory */
    if (!name || !*name) {
        say(cb, name, fmi2Error, "fmi2Instantiate: an instance name is required");
        return NULL;
    }
    if (utf8_length(name, MAX_NAME) < 0) {
        say(cb, "?", fmi2Error, "fmi2Instantiate: the instance name must be UTF-8 text of at most %d bytes",
            MAX_NAME);
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        say(cb, name, fmi2Error, "%s: fmi2Instantiate: this FMU supports co-simulation only", name);
        return NULL;
    }
    resdir = uri_to_path(location);
    if (!resdir) {
        say(cb, name, fmi2Error, "%s: fmi2Instantiate: fmuResourceLocation %s is not a local file:// URI",
            name, location ? location : "NULL");
        return NULL;
    }
    m = module_for(resdir, err, sizeof err);
    free(resdir);
    if (!m) {
        say(cb, name, fmi2Error, "%s: fmi2Instantiate: %s", name, err);
        return NULL;
    }
    if (!guid || strcmp(guid, m->guid) != 0) {
        say(cb, name, fmi2Error, "%s: fmi2Instantiate: GUID %s does not match this FMU's %s", name,
            guid ? guid : "NULL", m->guid);
        return NULL;
    }
    i = calloc(1, sizeof *i);
    if (!i || !(i->name = strdup(name))) {
        free(i);
        say(cb, name, fmi2Error, "%s: fmi2Instantiate: out of memory", name);
        return NULL;
    }
    i->cb = cb;
    i->logging_on = loggingOn;
    pthread_mutex_lock(&lock);
    i->id = new_id();
    pthread_mutex_unlock(&lock);
    {
        fmi2CallbackFunctions relay = {relay_log, cb->allocateMemory, cb->freeMemory, cb->stepFinished,
                                       (fmi2ComponentEnvironment)i->id};
        if (!(i->relay = malloc(sizeof *i->relay))) {
            free(i->name);
            free(i);
            say(cb, name, fmi2Error, "%s: fmi2Instantiate: out of memory", name);
            return NULL;
        }
        memcpy(i->relay, &relay, sizeof relay);
    }
    /* listed before pythonfmu instantiates, so that what it logs meanwhile reaches the host */
    i->magic = INSTANCE_MAGIC;
    i->state = INSTANTIATED;
    i->mod = m;
    pthread_mutex_lock(&lock);
    i->next = instances;
    instances = i;
    pthread_mutex_unlock(&lock);
    /* no block (out of memory): the slave binds none, and every call is forwarded */
    int offered = share_new(i, m) && offer_shared(i->sh, 1);
    inner = m->fn.Instantiate(name, type, guid, location, i->relay, visible, fmi2True);
    if (offered) (void)offer_shared(i->sh, 0);
    if (!inner) {
        Instance **p;
        pthread_mutex_lock(&lock);
        for (p = &instances; *p && *p != i; p = &(*p)->next) {
        }
        if (*p) *p = i->next;
        pthread_mutex_unlock(&lock);
        i->magic = 0;
        free(i->relay);
        free(i->name);
        free(i->sh); /* the slave that may have bound it was never made, or is released */
        free(i);
        return NULL; /* pythonfmu has logged why */
    }
    i->inner = inner;
    return (fmi2Component)i->id;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Instance *i = live(c), **p;
    Handle *h, *next;
    if (!i) return;
    pthread_mutex_lock(&lock);
    for (p = &instances; *p && *p != i; p = &(*p)->next) {
    }
    if (*p) *p = i->next;
    pthread_mutex_unlock(&lock);
    for (h = unlink_handles(i); h; h = next) {
        next = h->next;
        /* a state pythonfmu fails to free may have released the instance: stop calling it */
        if (i->state != DEAD && i->mod->fn.FreeFMUstate(i->inner, &h->inner) >= fmi2Error) i->state = DEAD;
        free(h);
    }
    if (i->state != DEAD) { /* a dead one leaks: never touched, its relay and block kept for it */
        i->mod->fn.FreeInstance(i->inner);
        free(i->relay);
        free(i->sh);
    }
    i->magic = 0;
    free(i->name);
    free(i);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    ENTER("fmi2SetDebugLogging", ANY_BUT_DEAD);
    if (n > 0 && !cats) return REFUSE(i, "%s: fmi2SetDebugLogging: categories is NULL with nCategories = %zu", i->name, n);
    for (size_t k = 0; k < n; ++k)
        if (!cats[k]) return REFUSE(i, "%s: fmi2SetDebugLogging: category %zu is NULL", i->name, k);
    i->logging_on = on; /* pythonfmu keeps logging: relay_log filters for the host */
    return inner_status(i, "fmi2SetDebugLogging", i->mod->fn.SetDebugLogging(i->inner, fmi2True, n, cats));
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                                      fmi2Boolean stopDefined, fmi2Real stop) {
    ENTER("fmi2SetupExperiment", B(INSTANTIATED));
    if (!isfinite(start) || (stopDefined && !(isfinite(stop) && stop >= start)))
        return REFUSE(i, "%s: fmi2SetupExperiment: startTime = %g, stopTime = %g: need finite times, "
                      "stopTime >= startTime", i->name, start, stop);
    fmi2Status s = inner_status(i, "fmi2SetupExperiment",
                                i->mod->fn.SetupExperiment(i->inner, tolDefined, tol, start, stopDefined, stop));
    if (s <= fmi2Warning) i->time = start;
    return s;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER("fmi2EnterInitializationMode", B(INSTANTIATED));
    fmi2Status s = inner_status(i, "fmi2EnterInitializationMode", i->mod->fn.EnterInitializationMode(i->inner));
    if (s <= fmi2Warning) i->state = INIT_MODE;
    return s;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER("fmi2ExitInitializationMode", B(INIT_MODE));
    fmi2Status s = inner_status(i, "fmi2ExitInitializationMode", i->mod->fn.ExitInitializationMode(i->inner));
    if (s <= fmi2Warning) i->state = STEP_COMPLETE;
    /* a bad parameter is not turned into fmi2Error here: libcosim aborts its host on a
     * failing fmi2ExitInitializationMode.  The slave has logged it (relay_log passes it on
     * with logging off too), sets "failed" and refuses every step, and after the first
     * refusal fmi2Terminated is true, so FMPy's simulate stops with that message. */
    return s;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER("fmi2Terminate", B(STEP_COMPLETE) | B(STEP_FAILED));
    fmi2Status s = inner_status(i, "fmi2Terminate", i->mod->fn.Terminate(i->inner));
    if (s <= fmi2Warning) i->state = TERMINATED;
    return s;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    ENTER("fmi2Reset", ANY_BUT_DEAD);
    /* pythonfmu makes a new slave object, which binds the block again (or forwarding resumes) */
    int offered = 0;
    if (i->sh) {
        memset(&i->sh->bound, 0, sizeof(Shared) - offsetof(Shared, bound));
        offered = offer_shared(i->sh, 1);
    }
    fmi2Status s = inner_status(i, "fmi2Reset", i->mod->fn.Reset(i->inner));
    if (offered) (void)offer_shared(i->sh, 0);
    if (s <= fmi2Warning) {
        i->state = INSTANTIATED;
        i->time = 0.0;
        i->discarded = 0;
    }
    return s;
}

/* ---- variables ---------------------------------------------------------------------- */
static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};
static const char *const CAUSALITY_NAMES[] = {"a parameter", "a calculated parameter", "an input", "an output",
                                              "a local variable", "the independent variable"};

/** Check the value references of a get or set of `type`; log the first bad one. */
static int check_refs(Instance *i, const char *call, const fmi2ValueReference vr[], size_t n,
                      const void *values, int type, int set) {
    const Module *m = i->mod;
    if (n == 0) return 1;
    if (!vr || !values) {
        say(i->cb, i->name, fmi2Error, "%s: %s: NULL %s array with nvr = %zu", i->name, call,
            vr ? "value" : "value reference", n);
        return 0;
    }
    for (size_t k = 0; k < n; ++k) {
        const Var *v = vr[k] < m->nvars && m->vars[vr[k]].present ? &m->vars[vr[k]] : NULL;
        if (!v) {
            say(i->cb, i->name, fmi2Error, "%s: %s: unknown value reference %u", i->name, call, vr[k]);
            return 0;
        }
        if (v->type != type) {
            say(i->cb, i->name, fmi2Error, "%s: %s: value reference %u (%s) is of type %s, not %s", i->name,
                call, vr[k], v->name, TYPE_NAMES[v->type], TYPE_NAMES[type]);
            return 0;
        }
        if (!set) continue;
        /* FMI 2.0 section 4.2.4, fmi2SetXXX: in instantiated and initializationMode
         * variables with initial exact/approx (our parameters) and inputs; in stepComplete
         * inputs and tunable parameters only.  Outputs (initial calculated) never. */
        if (v->variability == V_CONSTANT || (v->causality != C_PARAMETER && v->causality != C_INPUT)) {
            say(i->cb, i->name, fmi2Error, "%s: %s: %s (value reference %u) is %s: it cannot be set", i->name,
                call, v->name, vr[k], v->variability == V_CONSTANT ? "a constant" : CAUSALITY_NAMES[v->causality]);
            return 0;
        }
        if (i->state == STEP_COMPLETE && v->causality == C_PARAMETER && v->variability != V_TUNABLE) {
            say(i->cb, i->name, fmi2Error, "%s: %s: %s is a fixed parameter: it cannot change after "
                "initialization (fmi2Reset the instance to change it)", i->name, call, v->name);
            return 0;
        }
        if (type == T_REAL && !isfinite(((const fmi2Real *)values)[k])) {
            say(i->cb, i->name, fmi2Error, "%s: %s: %s %s = %s: must be a finite number (refused; the value "
                "is unchanged)", i->name, call, v->causality == C_INPUT ? "input" : "parameter", v->name,
                isnan(((const fmi2Real *)values)[k]) ? "nan" : ((const fmi2Real *)values)[k] > 0 ? "inf" : "-inf");
            return 0;
        }
        if (type == T_STRING && !((const fmi2String *)values)[k]) {
            say(i->cb, i->name, fmi2Error, "%s: %s: NULL string for %s", i->name, call, v->name);
            return 0;
        }
        if (type == T_STRING && utf8_length(((const fmi2String *)values)[k], MAX_STRING) < 0) {
            say(i->cb, i->name, fmi2Error, "%s: %s: %s must be UTF-8 text of at most %d bytes (refused; the "
                "value is unchanged)", i->name, call, v->name, MAX_STRING);
            return 0;
        }
    }
    return 1;
}

static void share_mark(Instance *i, fmi2ValueReference vr, double x, int real);
/* Integer and Boolean values from the block (ival); Strings always from the slave. */
#define GETTER(Name, CType, TYPE)                                                                  \
    EXPORT fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n,      \
                                    CType value[]) {                                               \
        ENTER("fmi2Get" #Name, GET_STATES);                                                        \
        if (!check_refs(i, "fmi2Get" #Name, vr, n, value, TYPE, 0)) return fmi2Error;              \
        if (n == 0) return fmi2OK;                                                                 \
        if (TYPE != T_STRING && SHARED(i)) {                                                       \
            for (size_t k = 0; k < n; ++k) memcpy(&value[k], &i->ival[vr[k]], sizeof(int32_t));    \
            return fmi2OK;                                                                         \
        }                                                                                          \
        return inner_status(i, "fmi2Get" #Name, i->mod->fn.Get##Name(i->inner, vr, n, value));     \
    }
/* A set into the block: an input outside its declared range, or any parameter, makes the
 * next step go through the slave's checks (unchecked), as its own setters did; an input
 * makes the fed outputs stale.  Booleans are stored as 0 or 1. */
#define SETTER(Name, CType, TYPE)                                                                  \
    EXPORT fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t n,      \
                                    const CType value[]) {                                         \
        ENTER("fmi2Set" #Name, SET_STATES);                                                        \
        if (!check_refs(i, "fmi2Set" #Name, vr, n, value, TYPE, 1)) return fmi2Error;              \
        if (n == 0) return fmi2OK;                                                                 \
        if (TYPE != T_STRING && SHARED(i)) {                                                       \
            for (size_t k = 0; k < n; ++k) {                                                       \
                int32_t x;                                                                         \
                memcpy(&x, &value[k], sizeof x);                                                   \
                i->ival[vr[k]] = TYPE == T_BOOLEAN ? (x != 0) : x;                                 \
                share_mark(i, vr[k], 0.0, 0);                                                      \
            }                                                                                      \
            return fmi2OK;                                                                         \
        }                                                                                          \
        return inner_status(i, "fmi2Set" #Name, i->mod->fn.Set##Name(i->inner, vr, n, value));     \
    }
static void share_mark(Instance *i, fmi2ValueReference vr, double x, int real) {
    if (i->mod->vars[vr].causality != C_INPUT) { /* a parameter: checked at initialization */
        i->sh->unchecked = 1;
        return;
    }
    i->sh->stale = 1;
    /* the slave checks Real inputs against lo and hi, others itself */
    if (!real || !(i->lo[vr] <= x && x <= i->hi[vr])) i->sh->unchecked = 1;
}
/* No output leaves with fmi2OK unless it is finite: whatever the slave computed, a NaN or an
 * infinity (an overflow from huge inputs, say) is refused with the variable named.  A fed
 * output read after an input changed is computed by the slave (forwarded). */
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    ENTER("fmi2GetReal", GET_STATES);
    if (!check_refs(i, "fmi2GetReal", vr, n, value, T_REAL, 0)) return fmi2Error;
    if (n == 0) return fmi2OK;
    fmi2Status s = fmi2OK;
    int forward = !SHARED(i);
    if (!forward && i->sh->stale)
        for (size_t k = 0; k < n && !forward; ++k) forward = i->fed[vr[k]];
    if (forward) {
        s = inner_status(i, "fmi2GetReal", i->mod->fn.GetReal(i->inner, vr, n, value));
        if (s > fmi2Warning) return s;
    } else {
        for (size_t k = 0; k < n; ++k) value[k] = i->real[vr[k]];
    }
    for (size_t k = 0; k < n; ++k)
        if (!isfinite(value[k]))
            return REFUSE(i, "%s: fmi2GetReal: %s = %s is not a finite number (the inputs or parameters "
                          "put the model out of its range); refused", i->name, i->mod->vars[vr[k]].name,
                          isnan(value[k]) ? "nan" : value[k] > 0 ? "inf" : "-inf");
    return s;
}
EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    ENTER("fmi2SetReal", SET_STATES);
    if (!check_refs(i, "fmi2SetReal", vr, n, value, T_REAL, 1)) return fmi2Error;
    if (n == 0) return fmi2OK;
    if (!SHARED(i)) return inner_status(i, "fmi2SetReal", i->mod->fn.SetReal(i->inner, vr, n, value));
    for (size_t k = 0; k < n; ++k) {
        i->real[vr[k]] = value[k];
        share_mark(i, vr[k], value[k], 1);
    }
    return fmi2OK;
}
GETTER(Integer, fmi2Integer, T_INTEGER)
GETTER(Boolean, fmi2Boolean, T_BOOLEAN)
GETTER(String, fmi2String, T_STRING)
SETTER(Integer, fmi2Integer, T_INTEGER)
SETTER(Boolean, fmi2Boolean, T_BOOLEAN)
SETTER(String, fmi2String, T_STRING)

/* ---- stepping ----------------------------------------------------------------------- */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    ENTER("fmi2DoStep", B(STEP_COMPLETE));
    if (!isfinite(t) || !isfinite(h) || h <= 0.0)
        return REFUSE(i, "%s: fmi2DoStep: currentCommunicationPoint = %g, communicationStepSize = %g: "
                      "need finite values and a step > 0 (refused; the instance is unchanged)", i->name, t, h);
    fmi2Status s;
    int64_t ran = 0;
    if (SHARED(i) && !i->sh->failed && !i->sh->unchecked) {
        Shared *b = i->sh;
        if (b->stepless) {
            ran = FAST_OK; /* its step changes nothing: the slave is not entered */
        } else if (b->nfast > 0 && b->nfast <= FAST_SLOTS && b->fast_fn) {
            for (int k = 0; k < b->nfast; ++k)
                if (b->fast_h[k] == h) {
                    /* the result from the block's cell, not the return value, which numba
                     * leaves undefined if the function raised (the cell then stays 0) */
                    (void)((FastStep)(uintptr_t)b->fast_fn)((int64_t)b->fast_arg[k]);
                    ran = *(const int64_t *)(uintptr_t)b->fast_arg[k];
                    break;
                }
        }
    }
    if (ran == FAST_OK) {
        s = fmi2OK;
    } else { /* the slave decides, told what the compiled step found (it leaves no trace but
              * the outputs of a non-finite step, which the slave then checks and reports) */
        if (i->sh) i->sh->ran = (int32_t)(ran > FAST_OK && ran <= FAST_LAST ? ran : 0);
        s = inner_status(i, "fmi2DoStep", i->mod->fn.DoStep(i->inner, t, h, noSetPrior));
        if (i->sh) i->sh->ran = 0;
    }
    /* fmi2Discard: the slave refused the whole step (it logged why) and kept its state at
     * currentCommunicationPoint (gearcore/fmi/framework/slave.py, do_step), so the instance stays in
     * stepComplete: a master may change inputs and step again (e.g. smaller), besides what
     * FMI 2.0 allows in stepFailed (restore a state, terminate, reset).  stepFailed, meant
     * for a step computed only in part, is therefore never entered. */
    if (s <= fmi2Warning) i->time = t + h;
    /* after a refusal fmi2Terminated is true: a simple master (FMPy's simulate) then stops at
     * fmi2LastSuccessfulTime instead of retrying the same step forever; a master that can
     * shorten the step may still do so, the instance being unchanged */
    i->discarded = (s == fmi2Discard);
    return s;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    ENTER("fmi2CancelStep", 0); /* only in stepInProgress, which fmi2DoStep never enters here */
    return fmi2Error;
}

static fmi2Status status_kind(fmi2Component c, const char *call, fmi2StatusKind kind, void *value) {
    ENTER(call, STATUS_STATES);
    if (!value) return REFUSE(i, "%s: %s: NULL value", i->name, call);
    if (strcmp(call, "fmi2GetRealStatus") == 0 && kind == fmi2LastSuccessfulTime) {
        *(fmi2Real *)value = i->time;
        return fmi2OK;
    }
    if (strcmp(call, "fmi2GetBooleanStatus") == 0 && kind == fmi2Terminated) {
        *(fmi2Boolean *)value = i->discarded ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return fmi2Discard; /* FMI 2.0: a status the slave cannot provide */
}
EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) {
    return status_kind(c, "fmi2GetStatus", s, v);
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) {
    return status_kind(c, "fmi2GetRealStatus", s, v);
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) {
    return status_kind(c, "fmi2GetIntegerStatus", s, v);
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) {
    return status_kind(c, "fmi2GetBooleanStatus", s, v);
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) {
    return status_kind(c, "fmi2GetStringStatus", s, v);
}

/* Capabilities the modelDescription does not declare (providesDirectionalDerivative,
 * canInterpolateInputs, maxOutputDerivativeOrder): refused, never forwarded. */
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real dv[],
                                               fmi2Real df[]) {
    (void)u, (void)nu, (void)z, (void)nz, (void)dv, (void)df;
    ENTER("fmi2GetDirectionalDerivative", GET_STATES);
    return REFUSE(i, "%s: fmi2GetDirectionalDerivative: not provided by this FMU", i->name);
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    ENTER("fmi2SetRealInputDerivatives", SET_STATES);
    return REFUSE(i, "%s: fmi2SetRealInputDerivatives: this FMU cannot interpolate inputs", i->name);
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)n, (void)order, (void)value;
    ENTER("fmi2GetRealOutputDerivatives", GET_STATES);
    return REFUSE(i, "%s: fmi2GetRealOutputDerivatives: this FMU provides no output derivatives", i->name);
}

/* ---- FMU states ---------------------------------------------------------------------- */
/** The handle h if an instance of i's FMU issued it and it is not freed (pointer
 *  comparison only: h is never dereferenced unless found); NULL otherwise.  With unlink,
 *  it is also taken out of the list (fmi2FreeFMUstate). */
static Handle *issued(Instance *i, fmi2FMUstate h, int unlink) {
    Handle **p, *found = NULL;
    pthread_mutex_lock(&lock);
    for (p = &i->mod->handles; *p; p = &(*p)->next)
        if ((*p)->id == (uintptr_t)h) {
            found = *p;
            if (unlink) *p = found->next;
            break;
        }
    pthread_mutex_unlock(&lock);
    return found;
}

/** A new handle for an inner state obtained by `get` (new, or an issued one to update). */
static fmi2Status obtain(Instance *i, const char *call, fmi2FMUstate *out, int state,
                         fmi2Status (*get)(Instance *, fmi2FMUstate *, const void *, size_t),
                         const void *bytes, size_t size) {
    Handle *h;
    fmi2Status s;
    if (!out) return REFUSE(i, "%s: %s: FMUstate is NULL", i->name, call);
    fmi2FMUstate fresh = NULL;
    unsigned errors = i->errors;
    if (*out) { /* FMI 2.0: a previously obtained state, to be overwritten */
        if (!(h = issued(i, *out, 0)))
            return REFUSE(i, "%s: %s: *FMUstate is not a state of this FMU", i->name, call);
        if (!bytes) { /* fmi2GetFMUstate updates pythonfmu's state in place */
            s = inner_status(i, call, get(i, &h->inner, bytes, size));
            if (s <= fmi2Warning) h->state = state;
            return s;
        }
        /* a deserialized state replaces the old one only once the slave has accepted it */
        s = inner_status(i, call, get(i, &fresh, bytes, size));
        if (s > fmi2Warning) return s;
        if (i->errors != errors) {
            if (fresh) (void)i->mod->fn.FreeFMUstate(i->inner, &fresh);
            return fmi2Error;
        }
        (void)i->mod->fn.FreeFMUstate(i->inner, &h->inner);
        h->inner = fresh;
        h->state = state;
        return s;
    }
    if (!(h = calloc(1, sizeof *h))) return REFUSE(i, "%s: %s: out of memory", i->name, call);
    s = inner_status(i, call, get(i, &h->inner, bytes, size));
    if (s > fmi2Warning) {
        free(h); /* an inner state that may exist after a failure is abandoned with the instance */
        return s;
    }
    if (i->errors != errors) { /* the slave refused the payload (it logged why) */
        if (h->inner) (void)i->mod->fn.FreeFMUstate(i->inner, &h->inner);
        free(h);
        return fmi2Error;
    }
    h->state = state;
    h->owner = i;
    pthread_mutex_lock(&lock);
    h->id = new_id();
    h->next = i->mod->handles;
    i->mod->handles = h;
    pthread_mutex_unlock(&lock);
    *out = (fmi2FMUstate)h->id;
    return s;
}

static fmi2Status inner_get(Instance *i, fmi2FMUstate *s, const void *b, size_t n) {
    (void)b, (void)n;
    return i->mod->fn.GetFMUstate(i->inner, s);
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    ENTER("fmi2GetFMUstate", FMUSTATE_STATES);
    return obtain(i, "fmi2GetFMUstate", state, (int)i->state, inner_get, NULL, 0);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    ENTER("fmi2SetFMUstate", FMUSTATE_STATES);
    Handle *h = issued(i, state, 0);
    if (!h) return REFUSE(i, "%s: fmi2SetFMUstate: not a state of this FMU (never issued, or freed)", i->name);
    unsigned errors = i->errors;
    fmi2Status s = inner_status(i, "fmi2SetFMUstate", i->mod->fn.SetFMUstate(i->inner, h->inner));
    /* the slave checks a state as it checks its inputs; one it refuses it logs at fmi2Error
     * and leaves unapplied (raising would be fmi2Fatal in pythonfmu) */
    if (s <= fmi2Warning && i->errors != errors) return fmi2Error;
    /* The instance continues in the call state the FMU state was taken in; a deserialized
     * state (call state unknown) leaves the call state as it is. */
    if (s <= fmi2Warning && h->state != NO_STATE) i->state = (State)h->state;
    return s;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    ENTER("fmi2FreeFMUstate", FMUSTATE_STATES);
    Handle *h;
    if (!state) return REFUSE(i, "%s: fmi2FreeFMUstate: FMUstate is NULL", i->name);
    if (!*state) return fmi2OK; /* FMI 2.0: a NULL state is ignored */
    if (!(h = issued(i, *state, 1)))
        return REFUSE(i, "%s: fmi2FreeFMUstate: not a state of this FMU (never issued, or freed)", i->name);
    fmi2Status s = inner_status(i, "fmi2FreeFMUstate", i->mod->fn.FreeFMUstate(i->inner, &h->inner));
    free(h);
    *state = NULL;
    return s;
}

/* Serialized states: "GCSTATE2", payload length (8 bytes LE), FNV-1a-64 of the GUID field
 * and the payload (8 bytes LE), the GUID of the FMU that wrote it (48 bytes, NUL-padded: the
 * kind and its build, see gearcore/fmi/build.py), payload (pythonfmu's bytes).  The shim adds
 * and checks the frame, so corrupted or truncated bytes and states of another kind or build
 * never reach the Python deserializer; the slave checks the payload itself. */
#define MAGIC "GCSTATE2"
#define GUID_FIELD 48u
#define FRAME (24u + GUID_FIELD)

static uint64_t fnv1a64(const unsigned char *p, size_t n) {
    uint64_t h = 0xcbf29ce484222325ULL;
    while (n--) h = (h ^ *p++) * 0x100000001b3ULL;
    return h;
}
static uint64_t frame_hash(const unsigned char *frame, size_t n) {
    uint64_t h = fnv1a64(frame + 24, GUID_FIELD);
    for (const unsigned char *p = frame + FRAME; n--;) h = (h ^ *p++) * 0x100000001b3ULL;
    return h;
}
/** The frame's GUID field for this FMU (NUL-padded). */
static void guid_field(const Module *m, unsigned char out[GUID_FIELD]) {
    memset(out, 0, GUID_FIELD);
    memcpy(out, m->guid, strnlen(m->guid, GUID_FIELD - 1));
}
static void put64(unsigned char *p, uint64_t x) {
    for (int k = 0; k < 8; ++k) p[k] = (unsigned char)(x >> (8 * k));
}
static uint64_t get64(const unsigned char *p) {
    uint64_t x = 0;
    for (int k = 7; k >= 0; --k) x = (x << 8) | p[k];
    return x;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    ENTER("fmi2SerializedFMUstateSize", FMUSTATE_STATES);
    Handle *h = issued(i, state, 0);
    size_t n = 0;
    if (!h) return REFUSE(i, "%s: fmi2SerializedFMUstateSize: not a state of this FMU", i->name);
    if (!size) return REFUSE(i, "%s: fmi2SerializedFMUstateSize: size is NULL", i->name);
    fmi2Status s = inner_status(i, "fmi2SerializedFMUstateSize",
                                i->mod->fn.SerializedFMUstateSize(i->inner, h->inner, &n));
    if (s <= fmi2Warning) *size = n + FRAME;
    return s;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    ENTER("fmi2SerializeFMUstate", FMUSTATE_STATES);
    Handle *h = issued(i, state, 0);
    size_t n = 0;
    fmi2Status s;
    if (!h) return REFUSE(i, "%s: fmi2SerializeFMUstate: not a state of this FMU", i->name);
    if (!bytes) return REFUSE(i, "%s: fmi2SerializeFMUstate: bytes is NULL", i->name);
    s = inner_status(i, "fmi2SerializeFMUstate", i->mod->fn.SerializedFMUstateSize(i->inner, h->inner, &n));
    if (s > fmi2Warning) return s;
    if (size != n + FRAME)
        return REFUSE(i, "%s: fmi2SerializeFMUstate: size = %zu, but fmi2SerializedFMUstateSize gives %zu",
                      i->name, size, n + FRAME);
    s = inner_status(i, "fmi2SerializeFMUstate",
                     i->mod->fn.SerializeFMUstate(i->inner, h->inner, bytes + FRAME, n));
    if (s > fmi2Warning) return s;
    memcpy(bytes, MAGIC, 8);
    put64((unsigned char *)bytes + 8, n);
    guid_field(i->mod, (unsigned char *)bytes + 24);
    put64((unsigned char *)bytes + 16, frame_hash((const unsigned char *)bytes, n));
    return s;
}

static fmi2Status inner_deserialize(Instance *i, fmi2FMUstate *s, const void *b, size_t n) {
    return i->mod->fn.DeSerializeFMUstate(i->inner, (const fmi2Byte *)b, n, s);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                          fmi2FMUstate *state) {
    ENTER("fmi2DeSerializeFMUstate", FMUSTATE_STATES);
    const unsigned char *b = (const unsigned char *)bytes;
    unsigned char mine[GUID_FIELD];
    guid_field(i->mod, mine);
    if (!bytes || size < FRAME || memcmp(b, MAGIC, 8) != 0 || get64(b + 8) != size - FRAME ||
        get64(b + 16) != frame_hash(b, size - FRAME))
        return REFUSE(i, "%s: fmi2DeSerializeFMUstate: %zu bytes are not a serialized state of this FMU "
                      "(bad frame, length or checksum); refused", i->name, bytes ? size : 0);
    if (memcmp(b + 24, mine, GUID_FIELD) != 0)
        return REFUSE(i, "%s: fmi2DeSerializeFMUstate: the state was written by another FMU (another kind, "
                      "or another build of it: its GUID is not %s); refused", i->name, i->mod->guid);
    return obtain(i, "fmi2DeSerializeFMUstate", state, NO_STATE, inner_deserialize, b + FRAME, size - FRAME);
}
