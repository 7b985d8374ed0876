"""The quasi-steady plate model's terms (docs/model.md, "The quasi-steady plate model"):
the circulation due to rotation, the added mass and the skin friction of the spin about
the normal, as device functions of ``ChaffFields`` (kernels/dynamics.py)."""

import taichi as ti

from taichi_chaff.kernels.rigid import TINY


class PlateTerms:
    """The plate model's terms; a part of ``ChaffFields``."""

    @ti.func
    def plate_terms(self, p: ti.template(), i, vr, R, w, f):
        """The quasi-steady plate model's terms (docs/model.md, "The quasi-steady plate
        model"), at relative air velocity vr, attitude R and body-frame rate w, on the
        aerodynamic force f: the circulation due to rotation (thin-airfoil theory, C_R = pi
        of Andersen, Pesavento & Wang 2005; Helmbold's finite-span factor), acting at the
        centre, and the added mass of the plate along its normal. Returns the force that,
        over the plate's own mass, gives its acceleration less gravity."""
        nd = R[:, 1]
        wg = R @ w
        w_in = wg - wg.dot(nd) * nd  # in-plane rotation: the spin about nd sheds no circulation
        win2 = w[0] * w[0] + w[2] * w[2]
        if win2 > TINY * TINY and p.cr > 0.0:
            wn = ti.sqrt(win2)
            area = p.side_a * p.side_b
            chord = ti.max(p.side_b * ti.abs(w[0]), p.side_a * ti.abs(w[2])) / wn  # across the axis
            ar = area / (chord * chord)  # span along the axis over chord
            kappa = ar / (2.0 + ti.sqrt(ar * ar + 4.0))  # Helmbold: C_L,alpha / 2 pi
            f += (self.ay[i] * kappa * 0.25 * p.cr * p.rho * area * chord) * w_in.cross(vr)
        if p.added_mass > 0.0:
            # The fluid's impulse m_a nd (nd . vr) turns with the plate: -d/dt of it at
            # fixed vr; then (m + m_a nd nd^T) dv/dt = f + m g, solved by Sherman-Morrison.
            dn = wg.cross(nd)
            f -= p.added_mass * (dn * nd.dot(vr) + nd * dn.dot(vr))
            f -= (p.added_mass / (p.mass + p.added_mass)) * nd.dot(f + p.mass * p.gravity) * nd
        return f

    @ti.func
    def crossflow_friction(self, p: ti.template(), vr, R):
        """rho C_f U_t (J + J_perp): the spin about the normal's friction moment over w_y
        in the flow along the faces, U_t (docs/model.md, "The quasi-steady plate model",
        term 5): both faces, Blasius's C_f = 1.328 / sqrt(U_t c / nu), c = sqrt(a b)."""
        out = 0.0
        if p.spin_friction > 0.0:
            pl, ph = R[:, 0].dot(vr), R[:, 2].dot(vr)
            ut2 = pl * pl + ph * ph
            if ut2 > TINY * TINY:
                ut = ti.sqrt(ut2)
                a2, b2 = p.side_a * p.side_a, p.side_b * p.side_b
                area = p.side_a * p.side_b
                # J + J_perp over the area: polar moment plus the one across the flow
                jj = (a2 + b2 + (ph * ph * a2 + pl * pl * b2) / ut2) / 12.0
                cf = 1.328 / ti.sqrt(ut * ti.sqrt(area) / p.nu)
                out = p.rho * cf * ut * jj * area
        return out
