"""Simulated FSR402 tether-load sensor: the tether tension through the mount filter and the ADC.

Implements `spibot.devices.ForceSensor`; the sensor model itself (part spread, mount
compliance, ADC counts) is `spibot.core.fsr_model`.
"""

from __future__ import annotations

import mujoco
import numpy as np

from spibot.core import fsr_model
from spibot.core.fsr_model import ForceSensorParams
from spibot.devices import ForceReading
from spibot.sim.sensor_support import find_id, next_slot, pick_fault
from spibot.world.faults import DROPPED, FaultInjector, FaultSpec, SensorFaults


class SimForceSensor:
    """FSR402 on the tether platelet, sampled through the ADC at `params.rate_hz`.

    The tether tension comes from the `tether_force` (tendonlimitfrc) sensor; the mount filter
    integrates it at every `update`, so call it after every physics step (calling it only at
    the control tick would alias the tendon-limit chatter).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rng: np.random.Generator,
        params: ForceSensorParams | None = None,
        faults: FaultSpec | SensorFaults | None = None,
        part: fsr_model.FsrPart | None = None,
    ) -> None:
        self.model, self.data = model, data
        self.params = params or ForceSensorParams()
        self._rng = rng
        self.part = part or fsr_model.draw_part(self.params, rng)  # truth: not for the estimator
        sid = find_id(model, mujoco.mjtObj.mjOBJ_SENSOR, "tether_force")
        self._adr = int(model.sensor_adr[sid])
        self._sensordata = data.sensordata  # a view into MuJoCo's buffer, fetched once
        p = self.params
        self._fault = FaultInjector(
            pick_fault(faults, "force"),
            rng,
            lambda g: int(g.integers(p.counts_min, p.counts_max + 1)),
        )
        self._filter: fsr_model.MountFilter | None = None
        self._slow_error = float(rng.normal(0.0, p.repeatability))
        self._last_t: float | None = None
        self._last_sample_t = 0.0
        self._period = 1.0 / p.rate_hz
        self._next_sample = 0.0
        self._out: ForceReading | None = None

    @property
    def tether_force_n(self) -> float:
        """The raw (unfiltered) tether tension now (N)."""
        return max(float(self._sensordata[self._adr]), 0.0)

    @property
    def mount_force_n(self) -> float:
        """The tension after the mount's compliance (N) (truth, for tests and logs)."""
        return self._filter.value if self._filter is not None else 0.0

    def update(self, t: float) -> None:
        """One physics step at sim time t (tests and tools; the world uses `advance`)."""
        raw = self.tether_force_n
        if self._filter is None:
            # Start in steady state: the world starts at rest, not mid-payout.
            self._filter = fsr_model.MountFilter(self.params.mount_tau_s, raw)
        dt = 0.0 if self._last_t is None else t - self._last_t
        self._last_t = t
        self._filter.step(raw, dt)
        if t + 1e-9 >= self._next_sample:
            self._sample(t, self._filter.value)

    def advance(self, times: np.ndarray, rows: np.ndarray) -> None:
        """The physics steps of one tick at once: `times[k]` and `rows[k]` (data.sensordata
        after step k). The same mount filter steps and samples as `update` at every step,
        on plain floats (two scalar lags cost less in Python than any numpy call)."""
        forces = rows[:, self._adr].tolist()
        if self._filter is None:
            self._filter = fsr_model.MountFilter(self.params.mount_tau_s, max(forces[0], 0.0))
            self._last_t = float(times[0])
        step, mount = self._filter.step, self._filter
        last_t = self._last_t if self._last_t is not None else float(times[0])
        for t, raw in zip(times.tolist(), forces, strict=True):
            step(max(raw, 0.0), t - last_t)
            last_t = t
            if t + 1e-9 >= self._next_sample:
                self._sample(t, mount.value)
        self._last_t = last_t

    def _sample(self, t: float, mount_force_n: float) -> None:
        # The slow error's exact step spans the whole time since the previous sample.
        self._slow_error = fsr_model.repeatability_step(
            self._slow_error, t - self._last_sample_t, self.params, self._rng
        )
        self._last_sample_t = t
        counts = fsr_model.sample_counts(
            mount_force_n, self.params, self.part, self._rng, self._slow_error
        )
        faulted = self._fault.apply(t, counts)
        if faulted is not DROPPED:
            self._out = ForceReading(t=t, adc_counts=int(faulted))  # type: ignore[arg-type]
        self._next_sample = next_slot(t, 0.0, self._period)

    def read(self) -> ForceReading | None:
        out, self._out = self._out, None
        return out
