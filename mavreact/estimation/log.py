"""The estimator's own log on sim time: ``controller --estimator-csv FILE`` (``fly`` passes it).

One row per control step that reaches the next 1/50 s of sim time once the filter runs:
the estimate (``n, e, d`` m, ``vn, ve, vd`` m/s, ``qw, qx, qy, qz``), the biases (``bgx..`` rad/s,
``bax..`` m/s², ``bbaro`` m), the 1-sigma of position, velocity and attitude (``s_*``, from the
covariance's diagonal; attitude in rad, body axes), the innovations of the last fusions
(``i_vn.. i_n.. i_baro, i_hdg``), their test ratios (``r_vel, r_posh, r_posv, r_mag``), the
ESTIMATOR_STATUS ``flags`` and whether GPS is being fused (``gps``). The report draws it
against the simulator's ``truth.csv``. A ``SampledCsv``: written to ``FILE.part``, renamed on
``close()``.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mavreact.sampled_csv import SampledCsv

ESTIMATOR_HEADER = ("t,n,e,d,vn,ve,vd,qw,qx,qy,qz,bgx,bgy,bgz,bax,bay,baz,bbaro,"
                    "s_n,s_e,s_d,s_vn,s_ve,s_vd,s_ax,s_ay,s_az,"
                    "i_vn,i_ve,i_vd,i_n,i_e,i_d,i_baro,i_hdg,r_vel,r_posh,r_posv,r_mag,flags,gps")
ESTIMATOR_RATE_HZ = 50.0


class EstimatorLog(SampledCsv):
    def __init__(self, path: str | Path, rate_hz: float = ESTIMATOR_RATE_HZ, on_error=None) -> None:
        super().__init__(path, ESTIMATOR_HEADER, rate_hz, on_error)

    def record(self, time_usec: int, est) -> None:
        """One row of an ``EkfEstimator`` (nothing while it aligns or before the next sample time)."""
        ekf = getattr(est, "ekf", None)
        if ekf is None or not self.due(time_usec):
            return
        h = est.health
        sig = np.sqrt(np.maximum(np.diag(ekf.P)[:9], 0.0)).tolist()
        inn = est.innovations
        row = (time_usec * 1e-6, *ekf.p, *ekf.v, *ekf.q, *ekf.bg, *ekf.ba, ekf.bb, *sig, *inn["vel"], *inn["pos"],
               inn["baro"], inn["heading"], h.vel_ratio, h.pos_horiz_ratio, h.pos_vert_ratio, h.mag_ratio)
        self.write_row(time_usec, ",".join(repr(float(v)) for v in row) + f",{h.flags()},{int(h.gps_fusing)}")
