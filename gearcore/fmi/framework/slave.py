"""The slave framework of the gearcore FMUs: :class:`GearcoreSlave`, the base of every kind.

Every FMU declares its variables once (:mod:`~gearcore.fmi.framework.variables`); this base
registers them with pythonfmu, completes modelDescription.xml
(:mod:`~gearcore.fmi.framework.description`), checks inputs and parameters with one clear
logged message (fmi2Error, never a crash of the host), shares its values with the guard shim
(:class:`SharedValues`), steps the body models without a Python call per array (the fast
step), and saves the whole internal state for fmi2GetFMUstate / fmi2SetFMUstate.  The
physics lives in gearcore; a slave only maps variables to gearcore objects and calls them.
"""

from __future__ import annotations

import math
import sys
import weakref

from pythonfmu import Boolean, DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from ...base.errors import StepRefused
from .description import complete
from .variables import FAILED, INPUT, OUTPUT, PARAMETER, Var, range_text


_TYPES = {"Real": Real, "Integer": Integer, "String": String, "Boolean": Boolean}


def _finite_tree(x, depth: int = 0) -> bool:
    """True if ``x`` (a decoded internal state) holds only finite numbers, strings and None,
    in lists and string-keyed dicts nested at most 16 deep."""
    if depth > 16:
        return False
    if x is None or isinstance(x, (bool, str)):
        return True
    if isinstance(x, (int, float)):
        return math.isfinite(x)
    if isinstance(x, list):
        return all(_finite_tree(y, depth + 1) for y in x)
    if isinstance(x, dict):
        return all(isinstance(k, str) and _finite_tree(y, depth + 1) for k, y in x.items())
    return False


class SharedValues:
    """The Real, Integer and Boolean values of one instance, shared with the guard shim.

    The shim (gearcore/fmi/native/fmi2guard.c, "values without Python") serves the host's
    fmi2Get* and fmi2Set* from this block; the slave reads its inputs (and parameters) from
    it when a call enters Python and writes its outputs back before returning.  Layout: a
    128-byte header (magic, nvars, header size, then the int32 flags ``bound``, ``stepless``,
    ``failed``, ``unchecked``, ``stale``, ``ran``, ``nfast``, a spare; at byte 48 the
    compiled step's address, at 56 ``fast_h`` (4 float64: the step sizes armed), at 88
    ``fast_arg`` (4 uint64: their blocks), see :mod:`gearcore.dynamics.port_entry`),
    then per value reference ``real`` (float64),
    ``lo`` and ``hi`` (float64: the range a Real input must lie in to need no check),
    ``ival`` (int32: Integers and Booleans), ``fed`` and ``type`` (bytes).

    Parameters
    ----------
    address : int
        The block's address, as the shim offers it (``sys._gearcosim_shared``).
    variables : dict
        pythonfmu's ``vars`` (value reference -> variable) and ``decls``, the declared
        :class:`Var` by name.
    """

    BOUND, STEPLESS, FAILED, UNCHECKED, STALE, RAN, NFAST = 4, 5, 6, 7, 8, 9, 10
    #: armed compiled steps the shim holds at most
    SLOTS = 4
    TYPES = {"Real": 0, "Integer": 1, "Boolean": 2, "String": 3}

    def __init__(self, address: int, variables: dict, decls: dict):
        import ctypes

        if ctypes.string_at(address, 8) != b"GCSHARE2":
            raise ValueError("not a shared block")
        n, header = (ctypes.c_uint32 * 2).from_address(address + 8)
        if n != max(variables, default=-1) + 1:
            raise ValueError("another variable table")

        def view(offset, ctype, count, fmt):
            return memoryview((ctype * count).from_address(address + offset)).cast("B").cast(fmt)

        self.flags = view(0, ctypes.c_int32, header // 4, "i")
        self.fast_fn = view(48, ctypes.c_uint64, 1, "Q")
        self.fast_h = view(56, ctypes.c_double, self.SLOTS, "d")
        self.fast_arg = view(88, ctypes.c_uint64, self.SLOTS, "Q")
        self.real = view(header, ctypes.c_double, n, "d")
        self.lo = view(header + 8 * n, ctypes.c_double, n, "d")
        self.hi = view(header + 16 * n, ctypes.c_double, n, "d")
        self.ival = view(header + 24 * n, ctypes.c_int32, n, "i")
        self.fed = view(header + 28 * n, ctypes.c_uint8, n, "B")
        types = bytes(view(header + 29 * n, ctypes.c_uint8, n, "B"))
        for vr, var in variables.items():
            if types[vr] != self.TYPES[decls[var.name].type]:
                raise ValueError("another variable table")
        self._keep = address
        self.array = None  # numpy's view of real, made when a fast step needs it


class GearcoreSlave(Fmi2Slave):
    """Base of the gearcore FMUs: declared variables, checks, state, conformant XML."""

    VARIABLES: tuple = ()

    @classmethod
    def all_variables(cls) -> tuple:
        """The kind's variables and the ``failed`` status output every kind has."""
        return cls.VARIABLES + (FAILED,)
    #: True for compliances: outputs follow the inputs at once (direct feedthrough), and the
    #: slave has no state of its own (a step changes no output).
    FEEDTHROUGH = False
    #: Outputs of a feedthrough kind that depend on the parameters only (set at initialisation).
    PARAMETER_OUTPUTS: tuple = ()
    author = "gearcosim"
    license = "MIT"
    from ... import __version__ as version  # the one version string
    #: 0.1 s at the seed 004 sampling rate (25.6 kHz communication step).
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=0.1, step_size=1.0 / 25600)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {}
        self._unchecked = True
        self._initialized = False
        self._failure = ""
        self._dirty = True
        self._real_inputs = [(v.name, v.unit, v.min, v.max) for v in self.all_variables()
                             if v.causality == INPUT and v.type == "Real"]
        for v in self.all_variables():
            self.values[v.name] = v.start
            causality = {PARAMETER: Fmi2Causality.parameter, INPUT: Fmi2Causality.input,
                         OUTPUT: Fmi2Causality.output}[v.causality]
            variability = Fmi2Variability.fixed if v.causality == PARAMETER else Fmi2Variability.continuous
            if v.type != "Real" and v.causality != PARAMETER:
                variability = Fmi2Variability.discrete
            kw = dict(causality=causality, variability=variability, description=v.description,
                      getter=self._getter(v))
            if v.causality != OUTPUT:
                kw["setter"] = self._setter(v)
            else:
                kw["initial"] = Fmi2Initial.calculated
            self.register_variable(_TYPES[v.type](v.name, **kw), nested=False)
        self._real_names = {vr: var.name for vr, var in self.vars.items() if isinstance(var, Real)}
        self._real_outputs = tuple(v.name for v in self.all_variables() if v.causality == OUTPUT and v.type == "Real")
        # inputs only: parameters go through the generic setter (locked after initialisation).
        # Per value reference: the name and the range a value must lie in to need no check at
        # the next step (finite, within the declared min and max): one chained comparison
        # is False for nan, +-inf and a value out of range alike.
        big = sys.float_info.max
        declared = {v.name: v for v in self.VARIABLES}
        self._settable = {vr: (v.name, -big if v.min is None else v.min, big if v.max is None else v.max)
                          for vr, v in ((vr, declared.get(var.name)) for vr, var in self.vars.items())
                          if v is not None and v.causality == INPUT and v.type == "Real"}
        # feedthrough outputs that follow the inputs (the others, a compliance's c and d,
        # depend on the parameters only and are written at initialisation)
        fixed = set(self.PARAMETER_OUTPUTS)
        self._fed = frozenset(vr for vr, var in self.vars.items()
                              if var.causality == Fmi2Causality.output and var.name not in fixed)
        self._shared = None
        self._fast = {}  # step size -> the fast step's arguments (see _arm_fast)
        self._bind_shared()

    # --- values shared with the guard shim -----------------------------------------------
    def _bind_shared(self):
        """Take the block the guard shim offers this instance (SharedValues), if any: the
        shim then serves the host's value calls from it.  Without a shim (the build, a test
        in Python) or with a block that does not fit, the values stay in ``self.values``
        only and the shim forwards every call."""
        import threading
        from operator import itemgetter

        table = getattr(sys, "_gearcosim_shared", None)
        address = table.pop(threading.get_ident(), None) if isinstance(table, dict) else None
        if not address:
            return
        decls = {v.name: v for v in self.all_variables()}
        try:
            sh = SharedValues(address, self.vars, decls)
        except ValueError:
            return
        by_vr = sorted((vr, decls[var.name]) for vr, var in self.vars.items())
        kinds = {"Real": sh.real, "Integer": sh.ival, "Boolean": sh.ival}

        def group(select):
            """(names, getter of their values, the views and value references)"""
            rows = [(v.name, vr, v.type) for vr, v in by_vr if v.type in kinds and select(v)]
            return rows

        self._sh_inputs = group(lambda v: v.causality == INPUT)
        self._sh_settable = group(lambda v: v.causality != OUTPUT)
        self._sh_outputs = group(lambda v: v.causality == OUTPUT and v.name != "failed")
        self._sh_failed = next(vr for vr, v in by_vr if v.name == "failed")
        real_in = [(n, vr) for n, vr, t in self._sh_inputs if t == "Real"]
        self._sh_real_in = (tuple(n for n, _ in real_in),
                            # two spare items: a tuple even for one input (zip stops at the names)
                            itemgetter(*[vr for _, vr in real_in], 0, 0) if real_in else None)
        self._sh_other_in = [(n, vr, t) for n, vr, t in self._sh_inputs if t != "Real"]
        self._sh_real_out = [(n, vr) for n, vr, t in self._sh_outputs if t == "Real"]
        self._sh_other_out = [(n, vr, t) for n, vr, t in self._sh_outputs if t != "Real"]
        for vr, (name, lo, hi) in self._settable.items():
            sh.lo[vr], sh.hi[vr] = lo, hi
        for vr in self._fed if self.FEEDTHROUGH else ():
            sh.fed[vr] = 1
        self._shared = sh
        self._push_all()
        f = sh.flags
        # a step that changes nothing: a compliance whose outputs follow the inputs when read
        f[sh.STEPLESS] = int(self.FEEDTHROUGH and type(self).step is GearcoreSlave.step)
        f[sh.BOUND] = 1

    def _pull(self, rows):
        """Values of ``rows`` (name, vr, type) from the block into ``self.values``."""
        sh, values = self._shared, self.values
        real, ival = sh.real, sh.ival
        for name, vr, t in rows:
            values[name] = real[vr] if t == "Real" else (ival[vr] != 0 if t == "Boolean" else ival[vr])

    def _pull_inputs(self):
        """The inputs the host set, into ``self.values`` (a step, a fed output's refresh)."""
        sh = self._shared
        names, get = self._sh_real_in
        if get is not None:
            self.values.update(zip(names, get(sh.real)))
        if self._sh_other_in:
            self._pull(self._sh_other_in)
        if sh.flags[sh.UNCHECKED]:
            self._unchecked = True
        self._dirty = True

    def _pull_all(self):
        """Every value of the block into ``self.values``: the parameters and inputs the host
        set, and the outputs a fast step wrote (see :meth:`_fast_step`)."""
        sh = self._shared
        self._pull(self._sh_settable)
        self._pull(self._sh_outputs)
        if sh.flags[sh.UNCHECKED]:
            self._unchecked = True
        self._dirty = True

    def _push_outputs(self):
        """Outputs and the status flags into the block, as the host will get them."""
        sh, values = self._shared, self.values
        real = sh.real
        for name, vr in self._sh_real_out:
            real[vr] = values[name]
        for name, vr, t in self._sh_other_out:
            sh.ival[vr] = int(values[name])
        failed = bool(self._failure)
        sh.ival[self._sh_failed] = failed
        f = sh.flags
        f[sh.FAILED] = failed
        f[sh.UNCHECKED] = int(self._unchecked)

    def _push_all(self):
        sh, values = self._shared, self.values
        for name, vr, t in self._sh_settable:
            if t == "Real":
                sh.real[vr] = values[name]
            else:
                sh.ival[vr] = int(values[name])
        self._push_outputs()
        sh.flags[sh.STALE] = 0

    # --- variables ---------------------------------------------------------------------
    # The getters and setters reach the instance through a weak reference (or only through
    # self.values), so fmi2FreeInstance frees it at once (docs/architecture.md, "pythonfmu
    # workarounds"): a closure over self would wait, with its model, for the next full
    # garbage collection.
    def _getter(self, var: Var):
        name = var.name
        me = weakref.ref(self)
        if name == "failed":
            return lambda: bool(me()._failure)
        if var.causality == OUTPUT and self.FEEDTHROUGH and name not in self.PARAMETER_OUTPUTS:
            def get_value():
                s = me()
                if s._dirty and s._initialized and not s._failure:
                    s._refresh()
                return s.values[name]
            return get_value
        values = self.values  # never rebound: updated in place
        return lambda: values[name]

    def _setter(self, var: Var):
        me = weakref.ref(self)

        def set_value(value):
            s = me()
            if var.causality == PARAMETER and s._initialized:
                s.log(f"{var.name}: a parameter cannot change after initialization",
                      Fmi2Status.warning)
                return
            s.values[var.name] = value
            s._dirty = True
            s._unchecked = True
        return set_value

    def __getitem__(self, name):
        return self.values[name]

    # Fast paths for the calls a master makes every step: pythonfmu's generic versions go
    # through a lambda and a type check per variable.
    def get_real(self, vrs):
        """fmi2GetReal: the values of ``vrs``, refreshed from the shared block where the shim forwarded the call."""
        if self._shared is not None:  # the shim forwards a fed output read after an input changed
            self._pull_inputs()
            try:
                return self._get_real(vrs)
            finally:
                self._push_outputs()
                self._shared.flags[SharedValues.STALE] = 0
        return self._get_real(vrs)

    def _get_real(self, vrs):
        # a compliance's outputs are computed when one that follows the inputs is read
        if self._dirty and self.FEEDTHROUGH and self._initialized and not self._failure \
                and not self._fed.isdisjoint(vrs):
            self._refresh()
        names, values = self._real_names, self.values
        try:
            return [values[names[vr]] for vr in vrs]
        except KeyError:
            return super().get_real(vrs)  # raises pythonfmu's TypeError for a non-Real

    def set_real(self, vrs, reals):
        """fmi2SetReal: inputs are stored, and one out of its range or not finite makes the next
        step check them and refuse it by name; any other reference takes the generic path."""
        settable, values = self._settable, self.values
        for vr, x in zip(vrs, reals):
            entry = settable.get(vr)
            if entry is None:  # a parameter, an output, an unknown reference
                self._unchecked = True
                return super().set_real(vrs, reals)  # the generic checks and messages
            name, lo, hi = entry
            values[name] = x
            if not lo <= x <= hi:  # nan, +-inf or out of range
                self._unchecked = True  # checked at the next step, refused with its name
        self._dirty = True

    def _refresh(self):
        try:
            self.update_outputs()
        except Exception as exc:  # a non-finite input: logged, outputs kept
            self._failure = self._message(exc)
            self.log(self._failure, Fmi2Status.error)
        else:
            self._check_outputs("the inputs")
        self._dirty = False

    def _check_outputs(self, cause: str) -> bool:
        """Log (fmi2Error) a non-finite Real output, e.g. an overflow from huge finite inputs;
        the guard shim refuses to return it.  True if every output is finite."""
        values = self.values
        # one sum in the common case; it is not finite if any term is not (or on an overflow
        # of the sum itself, which the loop then tells apart)
        if math.isfinite(sum([values[n] for n in self._real_outputs])):
            return True
        problem = self._nonfinite_outputs()
        if problem is None:
            return True
        self.log(f"{self.__class__.__name__} {self.instance_name}: {problem} is not finite: {cause} "
                 "put the model out of its range", Fmi2Status.error)
        return False

    # --- FMI calls ---------------------------------------------------------------------
    def exit_initialization_mode(self):
        """fmi2ExitInitializationMode: check the parameters and build the model, or log why not."""
        # A bad parameter (or a package missing from the host) is logged as one line with
        # status fmi2Error (the guard shim passes it on even with logging off), sets the
        # output "failed", and every step is then refused (fmi2Discard, after which
        # fmi2Terminated is true: FMPy's simulate stops there with this message).  Not
        # raising (docs/architecture.md, "pythonfmu workarounds"), and an fmi2Error from
        # fmi2ExitInitializationMode makes libcosim abort its host.
        if self._shared is not None:
            self._pull_all()
            self._disarm()
            try:
                self._exit_initialization_mode()
            finally:
                self._push_all()
            return
        self._exit_initialization_mode()

    def _exit_initialization_mode(self):
        try:
            self._check_parameters()
            self._check_inputs()
            self.build()
            if self.fast_model() is not None:
                # what the fast step imports, imported with the build: an FMU bundles the
                # modules its build imports (gearcore.fmi.build traces them)
                from ...dynamics import port_entry  # noqa: F401
            self._initialized = True
            self.update_outputs()
        except Exception as exc:
            self._failure = self._message(exc)
            self.log(self._failure, Fmi2Status.error)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """fmi2DoStep: the compiled fast step where it applies, else the checked Python step."""
        if self._shared is None:
            return self._do_step(current_time, step_size)
        fast = self._fast.get(step_size)
        ran = self._shared.flags[SharedValues.RAN]  # the shim ran the compiled step: its code + 1
        if ran and fast is not None:
            if ran - 1 == fast[6]:  # PORT_NONFINITE: stepped, an output not finite
                return self._fast_nonfinite(fast[3], step_size)
        elif fast is not None and not self._failure and not self._shared.flags[SharedValues.UNCHECKED]:
            done = self._fast_step(fast)
            if done is not None:
                return done
        self._pull_all()
        try:
            ok = self._do_step(current_time, step_size)
        finally:
            self._push_outputs()
        if not ok:
            self._disarm()
        else:
            # one entry per step size: libcosim's nanosecond clock alternates two (39062 and
            # 39063 ns for 1/25600 s), each with its own sub-step and sensor coefficients
            if len(self._fast) >= SharedValues.SLOTS:
                self._disarm()
            armed = self._arm_fast(step_size)
            if armed is not None:
                self._fast[step_size] = armed
                self._publish_fast()
        return ok

    # --- the fast step ---------------------------------------------------------------------
    # A body's step with the block bound, once a step of the same size went through the
    # Python path: gearcore.dynamics.kernel.port_step reads the inputs from the block, steps
    # and writes the outputs there, in one compiled call.  What it cannot decide (another
    # stiffness or damping: maybe another sub-step count; a diverged step; an input the
    # shim found out of range) goes through the Python path above, which gives the same
    # result and message as without the block; the equivalence is tested
    # (tests/fmus/test_fmu_shared_values.py).
    def fast_model(self):
        """The body's model (a gearcore.dynamics.coupled.CoupledModel), or None: no fast step."""
        return None

    def fast_ports(self) -> list:
        """Per DOF of :meth:`fast_model`, the input names of its port (as :func:`read_ports`)."""
        return []

    def fast_outputs(self) -> list:
        """(output name, what, index) for every Real output a step writes, as
        ``update_outputs`` writes it (what: gearcore.dynamics.kernel OUT_*)."""
        return []

    def _arm_fast(self, step):
        """The arguments of the fast step for steps of ``step`` s, or None (not a body, not
        bound, or the Python path still has work the fast step does not do)."""
        m = self.fast_model()
        if m is None or self._failure or self._unchecked or getattr(self, "_warned", True) is False:
            return None
        import numpy as np

        from ...dynamics import kernel as K

        if m.sensor_cutoff and m._sos_h is None:
            return None
        vr_of = {var.name: vr for vr, var in self.vars.items()}
        ports = self.fast_ports()
        in_map = np.full((len(ports), 7), -1, dtype=np.int64)
        for i, names in enumerate(ports):
            in_map[i, :len(names)] = [vr_of[x] for x in names]
        rows = [(vr_of[name], what, index) for name, what, index in self.fast_outputs()]
        if {r[0] for r in rows} - {vr_of[n] for n in self._real_outputs}:
            return None
        out_map = np.array(rows, dtype=np.int64).reshape(-1, 3)
        sh = self._shared
        if sh.array is None:
            sh.array = np.frombuffer(sh.real, dtype=np.float64)
        from ...dynamics import port_entry

        a = port_entry.arm(m, sh.array, in_map, out_map, step)
        return (step, a.function, a.call_args, m, a.keep, K.PORT_OK, K.PORT_NONFINITE, a.block, a.entry)

    def _fast_step(self, fast):
        """The fast step; None when the Python path must take it (nothing has changed)."""
        # the kernel's status codes come with the arguments: an import statement here would
        # cost more than the rest of this method
        step, port_step, args, m, arrays, PORT_OK, PORT_NONFINITE = fast[:7]
        if arrays is not None:
            p, law_sources, filtered, step, h, sub, n = args
            code = port_step(p, law_sources, filtered, m.time, step, h, sub, n)
        else:
            code = port_step(*(args[:8] + (m.time,) + args[9:]))
        if code == PORT_OK:
            m.time += step
            return True
        if code != PORT_NONFINITE:
            return None  # nothing changed (a diverged step is put back): the Python path
        return self._fast_nonfinite(m, step)

    def _fast_nonfinite(self, m, step):
        """The end of a fast step whose outputs are not all finite (the state advanced, the
        outputs written): as the Python path, the step is done and refused, the instance failed."""
        m.time += step
        self._pull_all()
        try:
            if self._check_outputs("the step"):
                return True
            self._failure = f"{self.__class__.__name__} {self.instance_name}: a non-finite output"
            return False
        finally:
            self._push_outputs()
            self._disarm()

    def _publish_fast(self):
        """Hand the armed compiled steps to the guard shim, which then steps without Python."""
        sh = self._shared
        entries = [(h, f[7], f[8]) for h, f in self._fast.items() if f[7] is not None]
        sh.flags[sh.NFAST] = 0
        if not entries:
            return
        for k, (h, block, _) in enumerate(entries):
            sh.fast_h[k] = h
            sh.fast_arg[k] = block.ctypes.data
        sh.fast_fn[0] = entries[0][2]  # one function (gearcore.dynamics.port_entry) for every size
        sh.flags[sh.NFAST] = len(entries)

    def _disarm(self):
        """Forget the fast steps, the shim's first: their memory may be freed after this."""
        if self._shared is not None:
            self._shared.flags[SharedValues.NFAST] = 0
        self._fast = {}

    def _do_step(self, current_time: float, step_size: float) -> bool:  # noqa: C901
        # A failed step logs one line (status fmi2Error) and returns False, which pythonfmu
        # reports as fmi2Discard, not fatal (docs/architecture.md, "pythonfmu
        # workarounds").  A refused step (too
        # large, too stiff, diverging) leaves the state as it was: a smaller step may follow.
        if self._failure:  # after a failed initialisation or step the state is not usable
            self.log(f"{self._failure} (the instance cannot step; reset or re-instantiate it)",
                     Fmi2Status.error)
            return False
        try:
            self._check_inputs()
            if not (math.isfinite(step_size) and step_size > 0):
                raise StepRefused(f"communication step = {step_size!r}: must be a finite number > 0 s")
            self.step(current_time, step_size)
            if not self.FEEDTHROUGH:  # a compliance's outputs follow its inputs: computed when read
                self.update_outputs()
                if not self._check_outputs("the step"):
                    self._failure = f"{self.__class__.__name__} {self.instance_name}: a non-finite output"
                    return False
        except StepRefused as exc:
            self.log(self._message(exc) + " (step refused; the instance is unchanged)", Fmi2Status.error)
            return False
        except Exception as exc:
            self._failure = self._message(exc)
            self.log(self._failure, Fmi2Status.error)
            return False
        return True

    def _message(self, exc) -> str:
        text = str(exc).strip().splitlines()
        return f"{self.__class__.__name__} {self.instance_name}: {text[0] if text else type(exc).__name__}"

    def _check_inputs(self):
        # every input set through the generic setter, or non-finite through the fast path,
        # sets _unchecked; the fast path checks finiteness as values arrive
        if not self._unchecked:
            return

        values = self.values
        for name, unit, lo, hi in self._real_inputs:
            x = values[name]
            if not (isinstance(x, (int, float)) and math.isfinite(x)):
                raise StepRefused(f"input {name} = {x!r}: must be a finite number ({unit})")
            if (lo is not None and x < lo) or (hi is not None and x > hi):
                raise StepRefused(f"input {name} = {x!r}: must lie in [{lo}, {hi}] {unit}")
        self._unchecked = False

    def _check_parameters(self):
        """Every parameter within its declared range (the modelDescription's min and max)."""
        for v in self.VARIABLES:
            if v.causality != PARAMETER or v.type not in ("Real", "Integer"):
                continue
            x = self.values[v.name]
            ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            if v.items:
                if not (ok and x in range(1, len(v.items) + 1)):
                    named = ", ".join(f"{i} ({n})" for i, n in enumerate(v.items, 1))
                    raise ValueError(f"{v.name} = {x!r}: must be one of {named}")
                continue
            if v.type == "Integer":
                ok = ok and float(x).is_integer()
            if not ok:
                raise ValueError(f"{v.name} = {x!r}: must be a finite {'integer' if v.type == 'Integer' else 'number'}")
            if (v.min is not None and x < v.min) or (v.max is not None and x > v.max):
                unit = "" if v.unit == "1" else f" {v.unit}"
                raise ValueError(f"{v.name} = {x!r}: must lie in {range_text(v.min, v.max)}{unit}")

    # --- for subclasses ------------------------------------------------------------------
    def build(self):
        """Create the gearcore objects from the parameters (raise on a bad one)."""

    def step(self, t: float, h: float):
        """Advance the internal state from t to t + h."""

    def update_outputs(self):
        """Write the output values from the internal state."""

    def internal_state(self):
        """Everything beyond the registered variables needed to resume (JSON-able)."""
        return None

    def restore_internal_state(self, state):
        pass

    def require(self, ok: bool, name: str, value, allowed: str):
        """Raise a one-line parameter error naming the FMU variable."""
        if not ok:
            raise ValueError(f"{name} = {value!r}: {allowed}")

    # --- FMU state ---------------------------------------------------------------------
    def _get_fmu_state(self):
        # legal in every state from instantiation on: before build() there is no model yet
        if self._shared is not None:  # what the host set since the last call into Python
            self._pull_all()
        internal = self.internal_state() if self._initialized and not self._failure else None
        return {"values": dict(self.values), "initialized": self._initialized,
                "failure": self._failure, "internal": internal}

    def _set_fmu_state(self, state):
        # legal on a fresh or reset instance too: rebuild the model from the saved parameters
        # first, then restore its internal state.  A state is checked as the inputs are (every
        # variable of this kind, of its type, finite; the parameters in range once initialised)
        # and applied all or nothing: one that does not fit is logged at fmi2Error, which the
        # guard shim returns, and the instance is left as it was (raising would be fmi2Fatal)
        if self._shared is not None:  # restoring the instance as it is now, should it be refused
            self._pull_all()
            self._disarm()  # the model may be rebuilt: its arrays are new
        problem = self._state_problem(state)
        if problem is None:
            saved, values = dict(self.__dict__), dict(self.values)
            try:
                self._apply_state(state)
                problem = self._nonfinite_outputs()
            except Exception as exc:
                problem = self._message(exc)
            if problem is not None:
                self.__dict__.clear()
                self.__dict__.update(saved)
                self.values.clear()  # the same dict: the getters hold it
                self.values.update(values)
        if problem is not None:
            self.log(f"{self.__class__.__name__} {self.instance_name}: fmi2SetFMUstate: {problem}: not a "
                     "state of this FMU (refused; the instance is unchanged)", Fmi2Status.error)
        elif self._shared is not None:
            self._push_all()

    def _apply_state(self, state):
        self.values.update(state["values"])
        self._initialized = state["initialized"]
        self._failure = state["failure"]
        self._dirty = True
        self._unchecked = True
        if self._initialized and not self._failure:
            self.build()
            if state["internal"] is not None:
                self.restore_internal_state(state["internal"])
            self.update_outputs()
            self._dirty = False

    def _state_problem(self, state) -> str | None:
        """Why ``state`` is not one this kind wrote (None if it may be): its shape, and every
        value as the setters and :meth:`_check_parameters` would take it."""
        keys = {"values", "initialized", "failure", "internal"}
        if not isinstance(state, dict) or set(state) != keys:
            return "the state is not a mapping of " + ", ".join(sorted(keys))
        values = state["values"]
        if not isinstance(state["initialized"], bool) or not isinstance(state["failure"], str):
            return "initialized must be true or false and failure a string"
        if not isinstance(values, dict) or set(values) != set(self.values):
            return "its variables are not this kind's"
        for v in self.all_variables():
            x = values[v.name]
            if v.type == "Real":
                ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            elif v.type == "Integer":
                ok = isinstance(x, int) and not isinstance(x, bool) and -2**31 <= x < 2**31
            elif v.type == "Boolean":
                ok = isinstance(x, bool)
            else:
                ok = isinstance(x, str) and len(x.encode("utf-8", "surrogatepass")) <= 4096
            if not ok:
                return f"{v.name} = {x!r:.60}: not a {v.type} value this FMU takes"
        if state["initialized"] and not state["failure"]:
            current = dict(self.values)
            try:
                self.values.update(values)
                self._check_parameters()
            except ValueError as exc:
                return str(exc)
            finally:
                self.values.clear()
                self.values.update(current)
        internal = state["internal"]
        if internal is not None and not (state["initialized"] and not state["failure"]):
            return "an internal state without an initialised model"
        if not _finite_tree(internal):
            return "its internal state holds a non-finite or non-numeric value"
        return None

    def _nonfinite_outputs(self) -> str | None:
        """The first Real output that is not finite, as ``name = value`` (None: all finite)."""
        values = self.values
        for name in self._real_outputs:
            x = values[name]
            if not math.isfinite(x):
                return f"output {name} = {x!r}"
        return None

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        # not raising ("pythonfmu workarounds"): an unreadable payload becomes a state that
        # fmi2SetFMUstate refuses (_state_problem)
        import json

        try:
            return json.loads(bytes(state).decode("utf-8"))
        except Exception:
            return None

    # --- model description ----------------------------------------------------------------
    def to_xml(self, model_options=dict()):
        """pythonfmu's modelDescription.xml, completed from the declared variables."""
        return complete(super().to_xml(model_options), self.all_variables(), self.FEEDTHROUGH)


def require_packages(missing) -> None:
    """Raise a one-line error naming the package the host's Python lacks (an ImportError kept
    from the slave's import), so the host sees it in the log instead of a bare failure."""
    if missing is None:
        return
    name = getattr(missing, "name", None) or str(missing)
    raise ValueError(f"the host's Python ({sys.executable}, {sys.version.split()[0]}) cannot import "
                     f"{name!r} ({missing}); the FMU needs numpy, scipy and numba installed there "
                     "(documentation/externalDependencies.txt)")
