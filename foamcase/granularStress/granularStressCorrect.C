// fricoll granular stress: body of correct(volVectorField& fld) of the
// vectorCodedSource on U, called by simpleFoam after each momentum solve and
// after each pressure correction.
//
// 1. With "unidirectional yes" (the 1-D column of a uniform channel, where mass
//    conservation with an impermeable bed and free surface gives u = u(y) e
//    exactly) the velocity is projected on the flow direction e. Round-off in
//    the cross-stream component would otherwise couple to the pressure
//    equation and, with the tangent viscosity of the newton linearization much
//    smaller than the secant one, grow from iteration to iteration.
// 2. Convergence: once per iteration the discharge q = int(U & e) dV / A (A =
//    the column's bed area) is compared with the previous iteration's; after
//    "dischargeChecks" consecutive iterations with a relative change below
//    "dischargeTolerance" the run writes its fields and ends.
vector e(coeffs_.get<vector>("flowDirection"));
e /= mag(e);
if (coeffs_.get<bool>("unidirectional"))
{
    fld.primitiveFieldRef() = e*(e & fld.primitiveField());
    fld.correctBoundaryConditions();
}

static label lastIndex = -1;
static scalar qPrev = 0;
static label nSteady = 0;
const Time& runTime = mesh_.time();
if (runTime.timeIndex() != lastIndex)
{
    const scalar tol = coeffs_.get<scalar>("dischargeTolerance");
    const label nChecks = coeffs_.get<label>("dischargeChecks");
    const scalar area = coeffs_.get<scalar>("bedArea");
    const scalar q = gSum((e & fld.primitiveField())*mesh_.V())/area;
    const scalar change = mag(q - qPrev)/max(mag(q), VSMALL);
    nSteady = (lastIndex >= 0 && change < tol) ? nSteady + 1 : 0;
    Info<< "fricoll: discharge " << q << " relative change " << change << nl;
    qPrev = q;
    lastIndex = runTime.timeIndex();
    if (nSteady >= nChecks)
    {
        Info<< "fricoll: converged in " << runTime.timeName()
            << " iterations (discharge steady to " << tol << " for "
            << nChecks << " iterations)" << nl;
        const_cast<Time&>(runTime).writeAndEnd();
    }
}
