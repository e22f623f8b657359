/*---------------------------------------------------------------------------*\
  fricoll: granular stress of a dense suspension, for a vectorCodedSource
-------------------------------------------------------------------------------
Description
    Local granular stress laws for the momentum equation of a dense granular
    suspension flowing down a rough incline. Inlined by fricoll as the
    codeInclude of a vectorCodedSource fvOption (see granularStressAddSup.C).

    Two closures, selected by the entry "closure":

    frictionalCollisional (Ancey & Evesque 2000, eqs 25-29)
        tau = k sigma' + B Sigma^3 gammaDot^2/(rho^2 R g^3),
        Sigma = rho sigma'/(rho' cos(theta)), B = 1/A^2.
        In a uniform channel this reproduces the log profile (30).

    muI (Jop, Forterre & Pouliquen 2006)
        tau = mu(I) P, mu(I) = muS + (mu2 - muS)/(I0/I + 1),
        I = gammaDot d/sqrt(P/rhoP), P = sigma'.

    newtonian and bingham (verification closures with exact 1-D films)
        tau = tauY gammaDot/sqrt(gammaDot^2 + gammaDotReg^2) + eta gammaDot,
        tauY = yieldStress (bingham; 0 for newtonian), eta = viscosity. The
        case's fluid viscosity is 0 for them: eta is the whole stress.

    The rate-independent (Coulomb, yield) part is regularised,
        gammaDot -> gammaDot/sqrt(gammaDot^2 + gammaDotReg^2) in k sigma' and
        muS P, so the viscosity stays finite where the shear rate vanishes, and
    the kinematic granular viscosity is capped at nuMax.

Usage
    Entries read at run time from the fvOption dictionary (the C++ text is the
    same for every scene, so one compiled library serves them all):
    \table
        Property            | Description                      | Required
        closure             | frictionalCollisional, muI, newtonian or bingham | yes
        linearization       | newton (tangent) or picard (secant) | yes
        mixtureDensity      | rho [kg/m^3]                     | yes
        buoyantDensity      | rho' = phi (rhoP - rhoF) [kg/m^3]  | yes
        particleDensity     | rhoP [kg/m^3]                    | yes
        particleDiameter    | d = 2R [m]                       | yes
        gravity             | g [m/s^2]                        | yes
        slope               | theta [deg]                      | yes
        depth               | h, free surface at bedLevel + h [m] | yes
        bedLevel            | y of the bed [m]                 | yes
        flowDirection       | downslope unit vector (newton)   | yes
        frictionCoefficient | k [-]                            | frictionalCollisional
        collisionalCoefficient | B = 1/A^2 [-]                 | frictionalCollisional
        muS, mu2, I0        | mu(I) constants [-]              | muI
        viscosity           | eta [Pa s]                       | newtonian, bingham
        yieldStress         | tauY >= 0 [Pa]                   | bingham
        shearRateFloor      | gammaDotReg [1/s]                | yes
        viscosityCap        | nuMax [m^2/s]                    | yes
    \endtable
\*---------------------------------------------------------------------------*/

#include "fvc.H"
#include "fvm.H"
#include "wallFvPatch.H"
#include "OStringStream.H"

namespace Foam
{
namespace fricoll
{

//- Constants of the granular stress law, read and checked once per call
struct StressLaw
{
    bool muI;           //- true: mu(I); false: frictional-collisional
    bool viscoplastic;  //- true: newtonian or bingham (then muI is false)
    bool newton;        //- tangent (Newton) or secant (Picard) viscosity
    scalar rho;         //- mixture density [kg/m^3]
    scalar rhoB;        //- buoyant density [kg/m^3]
    scalar rhoP;        //- particle density [kg/m^3]
    scalar d;           //- particle diameter [m]
    scalar g;           //- gravity [m/s^2]
    scalar cosTheta;    //- cos(slope) [-]
    scalar sinTheta;    //- sin(slope) [-]
    scalar h;           //- depth [m]
    scalar yBed;        //- y of the bed [m]
    scalar k;           //- friction coefficient [-]
    scalar B;           //- collisional coefficient 1/A^2 [-]
    scalar muS, mu2, I0;
    scalar etaK;        //- eta/rho [m^2/s] (newtonian, bingham)
    scalar tauYK;       //- tauY/rho [m^2/s^2] (bingham)
    scalar gdReg;       //- shear-rate floor [1/s]
    scalar nuMax;       //- viscosity cap [m^2/s]
    vector flowDirection; //- unit vector down the slope

    static scalar positive(const dictionary& dict, const word& key)
    {
        const scalar v = dict.get<scalar>(key);
        if (!(v > 0))
        {
            FatalIOErrorInFunction(dict)
                << "entry '" << key << "' = " << v << " must be > 0"
                << exit(FatalIOError);
        }
        return v;
    }

    explicit StressLaw(const dictionary& dict)
    {
        const word closure(dict.get<word>("closure"));
        if
        (
            closure != "frictionalCollisional" && closure != "muI"
         && closure != "newtonian" && closure != "bingham"
        )
        {
            FatalIOErrorInFunction(dict)
                << "entry 'closure' = " << closure
                << ": use frictionalCollisional, muI, newtonian or bingham"
                << exit(FatalIOError);
        }
        muI = (closure == "muI");
        viscoplastic = (closure == "newtonian" || closure == "bingham");
        const word lin(dict.get<word>("linearization"));
        if (lin != "newton" && lin != "picard")
        {
            FatalIOErrorInFunction(dict)
                << "entry 'linearization' = " << lin
                << ": use newton or picard" << exit(FatalIOError);
        }
        newton = (lin == "newton");
        rho = positive(dict, "mixtureDensity");
        rhoB = positive(dict, "buoyantDensity");
        rhoP = positive(dict, "particleDensity");
        d = positive(dict, "particleDiameter");
        g = positive(dict, "gravity");
        const scalar slope = dict.get<scalar>("slope");
        if (!(slope >= 0 && slope < 90))
        {
            FatalIOErrorInFunction(dict)
                << "entry 'slope' = " << slope << " must be in [0, 90) deg"
                << exit(FatalIOError);
        }
        const scalar theta = degToRad(slope);
        cosTheta = Foam::cos(theta);
        sinTheta = Foam::sin(theta);
        h = positive(dict, "depth");
        yBed = dict.get<scalar>("bedLevel");
        flowDirection = dict.get<vector>("flowDirection");
        if (!(mag(flowDirection) > SMALL))
        {
            FatalIOErrorInFunction(dict)
                << "entry 'flowDirection' = " << flowDirection
                << " must be a non-zero vector" << exit(FatalIOError);
        }
        flowDirection /= mag(flowDirection);
        gdReg = positive(dict, "shearRateFloor");
        nuMax = positive(dict, "viscosityCap");
        k = B = muS = mu2 = I0 = etaK = tauYK = 0;
        if (viscoplastic)
        {
            etaK = positive(dict, "viscosity")/rho;
            if (closure == "bingham")
            {
                const scalar tauY = dict.get<scalar>("yieldStress");
                if (!(tauY >= 0))
                {
                    FatalIOErrorInFunction(dict)
                        << "entry 'yieldStress' = " << tauY << " must be >= 0"
                        << exit(FatalIOError);
                }
                tauYK = tauY/rho;
            }
        }
        else if (muI)
        {
            muS = positive(dict, "muS");
            mu2 = positive(dict, "mu2");
            I0 = positive(dict, "I0");
        }
        else
        {
            k = positive(dict, "frictionCoefficient");
            B = positive(dict, "collisionalCoefficient");
        }
    }

    //- Effective normal stress sigma' at height y [Pa]: the known
    //  overburden of the uniform channel (normal gravity is not solved)
    scalar sigmaEff(const scalar y) const
    {
        return rhoB*g*cosTheta*max(h - (y - yBed), scalar(0));
    }

    //- The implicit coefficient of the newton linearization on a face of unit
    //  normal nf [m^2/s]: the normal-normal part c2 nuT + (1 - c2) nuS of the
    //  tangent tensor, c2 = (nf & gu)^2/|gu|^2 (gu = grad(U & e) on the face),
    //  then moved the fraction blend towards nuS; nuT where gu = 0 or the face
    //  is normal to the flow (no shear there in fully developed flow)
    scalar faceTangent
    (
        const scalar nuS,
        const scalar nuT,
        const vector& nf,
        const vector& gu,
        const scalar blend
    ) const
    {
        scalar nuA = nuT;
        const scalar g2 = magSqr(gu);
        if (g2 > VSMALL && mag(nf & flowDirection) < 0.5)
        {
            const scalar c2 = sqr(nf & gu)/g2;
            nuA = c2*nuT + (1 - c2)*nuS;
        }
        if (blend > 0)
        {
            nuA += blend*(nuS - nuA);
        }
        return nuA;
    }

    //- Secant and tangent kinematic viscosities [m^2/s] at shear rate
    //  gd >= 0 [1/s] and effective normal stress sig >= 0 [Pa]:
    //  nuS = tau/(rho gd), nuT = (dtau/dgd)/rho, both capped at nuMax
    void viscosities(const scalar gd, const scalar sig, scalar& nuS, scalar& nuT) const
    {
        const scalar r2 = gd*gd + gdReg*gdReg;
        const scalar r = Foam::sqrt(r2);
        scalar tauOverGd = 0, dTau = 0;
        if (viscoplastic)
        {
            // kinematic: tauOverGd/rho = tauY/(rho r) + eta/rho
            nuS = tauYK/r + etaK;
            nuT = newton ? tauYK*gdReg*gdReg/(r2*r) + etaK : nuS;
            if (nuS > nuMax)
            {
                nuS = nuMax;
                nuT = nuMax;
            }
            nuT = min(nuT, nuMax);
            return;
        }
        if (muI)
        {
            // P = sig; gd0 = I0 sqrt(P/rhoP)/d is the rate where I = I0
            const scalar gd0 = I0*Foam::sqrt(sig/rhoP)/d;
            const scalar dm = (mu2 - muS)*sig;
            tauOverGd = muS*sig/r + (gd0 + gd > 0 ? dm/(gd0 + gd) : 0);
            dTau = muS*sig*gdReg*gdReg/(r2*r)
                 + (gd0 + gd > 0 ? dm*gd0/sqr(gd0 + gd) : 0);
        }
        else
        {
            // Sigma = rho g (h - y) = rho sigma'/(rho' cos(theta))
            const scalar Sigma = rho*sig/(rhoB*cosTheta);
            const scalar b = B*pow3(Sigma)/(sqr(rho)*0.5*d*pow3(g));
            tauOverGd = k*sig/r + b*gd;
            dTau = k*sig*gdReg*gdReg/(r2*r) + 2*b*gd;
        }
        nuS = tauOverGd/rho;
        nuT = newton ? dTau/rho : nuS;
        if (nuS > nuMax)
        {
            nuS = nuMax;
            nuT = nuMax;
        }
        nuT = min(nuT, nuMax);
    }
};

//- The velocity gradient on the faces, where the discrete momentum balance
//  is written: the interpolated cell gradient with its normal part replaced
//  by snGrad, and the shear rate sqrt(2)|symm(gradUf)| it gives
struct FaceGradient
{
    const volTensorField gradU;         //- cell gradient [1/s]
    const surfaceVectorField nf;        //- unit face normals
    const surfaceVectorField snGradU;   //- face-normal gradient [1/s]
    surfaceTensorField gradUf;          //- face gradient [1/s]
    const surfaceScalarField gammaDot;  //- face shear rate [1/s]

    explicit FaceGradient(const volVectorField& U)
    :
        gradU(fvc::grad(U)),
        nf(U.mesh().Sf()/U.mesh().magSf()),
        snGradU(fvc::snGrad(U)),
        gradUf(correctedFaceGradient(gradU, nf, snGradU)),
        gammaDot(Foam::sqrt(2.0)*mag(symm(gradUf)))
    {}

    static tmp<surfaceTensorField> correctedFaceGradient
    (
        const volTensorField& gradU,
        const surfaceVectorField& nf,
        const surfaceVectorField& snGradU
    )
    {
        tmp<surfaceTensorField> tg(fvc::interpolate(gradU));
        tg.ref() += nf*(snGradU - (nf & tg()));
        return tg;
    }
};


//- The face volume fraction the granular stress is weighted by: the smaller
//  alpha of the two cells, so that a face between the suspension and an air
//  cell carries no granular stress (the free surface is stress-free; a linear
//  weight there sees a vanishing shear rate, a large Coulomb viscosity and
//  glues the first air cell to the surface: docs/model.md section 13)
inline tmp<surfaceScalarField> minFaceFraction(const volScalarField& alpha)
{
    const fvMesh& mesh = alpha.mesh();
    tmp<surfaceScalarField> talphaf(fvc::interpolate(alpha));
    surfaceScalarField& alphaf = talphaf.ref();
    const labelUList& own = mesh.owner();
    const labelUList& nei = mesh.neighbour();
    forAll(alphaf, facei)
    {
        alphaf[facei] = min(alpha[own[facei]], alpha[nei[facei]]);
    }
    forAll(alphaf.boundaryField(), patchi)
    {
        const fvPatchScalarField& pa = alpha.boundaryField()[patchi];
        fvsPatchScalarField& pf = alphaf.boundaryFieldRef()[patchi];
        if (pa.coupled())
        {
            pf = min(pa.patchInternalField(), pa.patchNeighbourField());
        }
        else
        {
            pf = min(pa, pa.patchInternalField());
        }
    }
    alphaf = min(max(alphaf, scalar(0)), scalar(1));
    return talphaf;
}


//- A cell field registered on the mesh and written with the solution
inline volScalarField& writtenField
(
    const fvMesh& mesh,
    const word& name,
    const dimensionSet& dims
)
{
    if (!mesh.foundObject<volScalarField>(name))
    {
        volScalarField* f = new volScalarField
        (
            IOobject
            (
                name,
                mesh.time().timeName(),
                mesh,
                IOobject::NO_READ,
                IOobject::AUTO_WRITE
            ),
            mesh,
            dimensionedScalar(dims, Zero)
        );
        f->store();
    }
    return mesh.lookupObjectRef<volScalarField>(name);
}


//- The mesh's cells in columns along the unit vector "down" (gravity), for the
//  weight of the suspension above each cell: cells whose centres share the
//  same position across "down" (to 1e-6 of the mesh size) form a column, each
//  ordered from the top down. The columns of a block mesh with straight edges
//  along gravity; in parallel a column must lie on one processor (decompose
//  across gravity only). Built once per mesh (the mesh does not move).
struct GravityColumns
{
    labelList order;    //- the cells, column after column, top first
    labelList start;    //- column c is order[start[c] .. start[c + 1] - 1]
    scalarField height; //- extent of each cell along down, V/A_down [m]
    vector down;

    GravityColumns(const fvMesh& mesh, const vector& d)
    :
        order(identity(mesh.nCells())),
        start(),
        height(mesh.nCells(), Zero),
        down(d/mag(d))
    {
        const vectorField& C = mesh.C().primitiveField();
        const scalarField& V = mesh.V().field();
        // Projected area of each cell across down: half the sum of |Sf & down|
        scalarField area(mesh.nCells(), Zero);
        const vectorField& Sf = mesh.Sf().primitiveField();
        const labelUList& own = mesh.owner();
        const labelUList& nei = mesh.neighbour();
        forAll(own, facei)
        {
            const scalar a = 0.5*mag(Sf[facei] & down);
            area[own[facei]] += a;
            area[nei[facei]] += a;
        }
        forAll(mesh.boundary(), patchi)
        {
            const fvPatch& pp = mesh.boundary()[patchi];
            const labelUList& fc = pp.faceCells();
            const vectorField& pSf = pp.Sf();
            forAll(fc, i)
            {
                area[fc[i]] += 0.5*mag(pSf[i] & down);
            }
        }
        forAll(height, celli)
        {
            height[celli] = V[celli]/max(area[celli], VSMALL);
        }
        // Two unit vectors across down, and quantised positions along them
        vector e1(1, 0, 0);
        if (mag(e1 & down) > 0.9)
        {
            e1 = vector(0, 1, 0);
        }
        e1 -= (e1 & down)*down;
        e1 /= mag(e1);
        const vector e2(down ^ e1);
        const scalar tol = 1e-6*mag(mesh.bounds().span());
        List<FixedList<scalar, 3>> key(mesh.nCells());
        forAll(C, celli)
        {
            key[celli][0] = std::round((C[celli] & e1)/tol);
            key[celli][1] = std::round((C[celli] & e2)/tol);
            key[celli][2] = C[celli] & down;
        }
        std::sort
        (
            order.begin(),
            order.end(),
            [&key](const label a, const label b)
            {
                const FixedList<scalar, 3>& ka = key[a];
                const FixedList<scalar, 3>& kb = key[b];
                if (ka[0] != kb[0]) return ka[0] < kb[0];
                if (ka[1] != kb[1]) return ka[1] < kb[1];
                return ka[2] < kb[2];
            }
        );
        DynamicList<label> s;
        forAll(order, i)
        {
            const FixedList<scalar, 3>& k = key[order[i]];
            if
            (
                i == 0
             || k[0] != key[order[i - 1]][0]
             || k[1] != key[order[i - 1]][1]
            )
            {
                s.append(i);
            }
        }
        s.append(order.size());
        start.transfer(s);
    }

    //- The weight per unit area of alpha above each cell centre, times
    //  scale: scale (sum of alpha h over the cells above + alpha h/2 of the
    //  cell) [scale m]; on boundary faces the cell's value moved to the face
    //  centre along down
    tmp<volScalarField> weight
    (
        const volScalarField& alpha,
        const scalar scale,
        const dimensionSet& dims
    ) const
    {
        const fvMesh& mesh = alpha.mesh();
        tmp<volScalarField> tw
        (
            new volScalarField
            (
                IOobject("fricollColumnWeight", mesh.time().timeName(), mesh),
                mesh,
                dimensionedScalar(dims, Zero)
            )
        );
        volScalarField& w = tw.ref();
        const scalarField& a = alpha.primitiveField();
        for (label c = 0; c + 1 < start.size(); ++c)
        {
            scalar above = 0;
            for (label i = start[c]; i < start[c + 1]; ++i)
            {
                const label celli = order[i];
                const scalar ah = max(a[celli], scalar(0))*height[celli];
                w[celli] = scale*(above + 0.5*ah);
                above += ah;
            }
        }
        // processor (and cyclic) patches: the neighbour's values
        w.correctBoundaryConditions();
        const vectorField& C = mesh.C().primitiveField();
        forAll(w.boundaryField(), patchi)
        {
            fvPatchScalarField& pw = w.boundaryFieldRef()[patchi];
            if (pw.coupled())
            {
                continue;
            }
            const labelUList& fc = mesh.boundary()[patchi].faceCells();
            const vectorField& Cf = mesh.boundary()[patchi].Cf();
            forAll(pw, i)
            {
                const label celli = fc[i];
                pw[i] = max
                (
                    w[celli]
                  + scale*max(a[celli], scalar(0))*((Cf[i] - C[celli]) & down),
                    scalar(0)
                );
            }
        }
        return tw;
    }
};


//- The mesh's columns along "columnDirection", built on the first call and
//  shared by the pressure's column bound and the air's percolation (the
//  mesh does not change during a run)
inline const GravityColumns& meshColumns
(
    const fvMesh& mesh,
    const dictionary& dict
)
{
    static autoPtr<GravityColumns> columns;
    if (!columns.valid())
    {
        columns.reset
        (
            new GravityColumns(mesh, dict.get<vector>("columnDirection"))
        );
    }
    return columns();
}


//- The granular stress of a free-surface scenario ("normalStress pressure"):
//  on each face sigma' = alpha_f (rho'/rho) max(p_f - pressureSurface,
//  pressureFloor) from the solved pressure field "pressureField", the secant
//  viscosity nuS of the closure at the face shear rate (the same law as the
//  steady cases, capped at nuMax), and the stress div(rho nuS grad U)
//  implicit, its transpose part explicit ("transposeTerm"). In interFoam's
//  rho U equation (dimensions of a force) the dynamic viscosity rho nuS is
//  used; in a kinematic equation nuS. "downslopeGravity" is the weight of the
//  suspension along the bed of a periodic box, alpha rho gDown (alpha gDown
//  kinematic): the box's gravity is the normal component only, since a tilted
//  gravity cannot be periodic in p_rgh = p - rho g.x, and the air gets none
//  (it would race down the slope; in the real world its weight is balanced by
//  its own hydrostatic pressure).
inline void addPressureBasedStress
(
    const StressLaw& law,
    const dictionary& dict,
    const fvMesh& mesh,
    fvMatrix<vector>& eqn
)
{
    const volVectorField& U = eqn.psi();
    const bool dynamic = (eqn.dimensions()[dimensionSet::MASS] > 0.5);
    const volScalarField& alpha =
        mesh.lookupObject<volScalarField>(dict.get<word>("alphaField"));
    const volScalarField& p =
        mesh.lookupObject<volScalarField>(dict.get<word>("pressureField"));
    const scalar pFloor = dict.get<scalar>("pressureFloor");
    const scalar pSurface = dict.get<scalar>("pressureSurface");
    const vector gDown(dict.get<vector>("downslopeGravity"));
    const bool transpose = dict.get<bool>("transposeTerm");
    if (!(pFloor >= 0))
    {
        FatalIOErrorInFunction(dict)
            << "entry 'pressureFloor' = " << pFloor << " must be >= 0"
            << exit(FatalIOError);
    }

    const FaceGradient fg(U);
    const volTensorField& gradU = fg.gradU;
    const surfaceTensorField& gradUf = fg.gradUf;
    // "shearRate face" (the default): from the face gradient; "cell": from
    // the interpolated cell gradient, a stencil two cells wide that does not
    // see an odd-even (checkerboard) velocity mode, which the face gradient
    // turns into a shear rate, a smaller viscosity, and a creeping deposit
    const word rateStencil(dict.getOrDefault<word>("shearRateStencil", "face"));
    if (rateStencil != "face" && rateStencil != "cell")
    {
        FatalIOErrorInFunction(dict)
            << "entry 'shearRateStencil' = " << rateStencil
            << ": use face or cell" << exit(FatalIOError);
    }
    tmp<surfaceScalarField> tCellRate;
    if (rateStencil == "cell")
    {
        tCellRate = Foam::sqrt(2.0)*mag(symm(fvc::interpolate(gradU)));
    }
    const surfaceScalarField& gammaDot =
        tCellRate.valid() ? tCellRate() : fg.gammaDot;
    const tmp<surfaceScalarField> talphaf(minFaceFraction(alpha));
    const surfaceScalarField& alphaf = talphaf();
    const scalar ratio = law.rhoB/law.rho;
    // The solved pressure, or with "columnBound" beta in (0, 1] the solved
    // pressure bounded to [beta, 1/beta] times the weight of the suspension
    // above (beta = 1: that weight, the lithostatic pressure)
    surfaceScalarField pf(fvc::interpolate(p));
    const scalar beta = dict.getOrDefault<scalar>("columnBound", 0);
    if (!(beta >= 0 && beta <= 1))
    {
        FatalIOErrorInFunction(dict)
            << "entry 'columnBound' = " << beta << " must be in [0, 1]"
            << exit(FatalIOError);
    }
    if (beta > 0)
    {
        const GravityColumns& columns = meshColumns(mesh, dict);
        const surfaceScalarField wf
        (
            fvc::interpolate
            (
                columns.weight
                (
                    alpha, law.rho*dict.get<scalar>("columnGravity"),
                    dimPressure
                )
            )
        );
        forAll(pf, facei)
        {
            const scalar lo = beta*wf[facei];
            pf[facei] = pSurface
              + min(max(pf[facei] - pSurface, lo), wf[facei]/beta);
        }
        forAll(pf.boundaryField(), patchi)
        {
            fvsPatchScalarField& pp = pf.boundaryFieldRef()[patchi];
            const fvsPatchScalarField& pw = wf.boundaryField()[patchi];
            forAll(pp, i)
            {
                pp[i] = pSurface
                  + min(max(pp[i] - pSurface, beta*pw[i]), pw[i]/beta);
            }
        }
    }

    surfaceScalarField nuS
    (
        IOobject("nuGranularFace", mesh.time().timeName(), mesh),
        mesh,
        dimensionedScalar(dimViscosity, Zero)
    );
    surfaceScalarField sigf
    (
        IOobject("sigmaEffFace", mesh.time().timeName(), mesh),
        mesh,
        dimensionedScalar(dimPressure, Zero)
    );
    // The face weight min(1, alpha_f/s): s = 1 (the default) is alpha_f;
    // s < 1 gives the whole stress from alpha_f = s up, so that the cells of
    // a diffuse sloping surface keep their friction (the pressure there is
    // already the weight of the grains above)
    const scalar sat = dict.getOrDefault<scalar>("fractionSaturation", 1);
    if (!(sat > 0 && sat <= 1))
    {
        FatalIOErrorInFunction(dict)
            << "entry 'fractionSaturation' = " << sat << " must be in (0, 1]"
            << exit(FatalIOError);
    }
    // The pressure of still air at height z = -x & down, subtracted from p:
    // pressureSurface + airWeight (airLevel - z) [Pa]; airWeight = 0 (the
    // default) leaves pressureSurface alone
    const scalar airWeight = dict.getOrDefault<scalar>("airWeight", 0);
    tmp<surfaceScalarField> tpAir;
    if (airWeight != 0)
    {
        vector down(dict.get<vector>("columnDirection"));
        down /= mag(down);
        const scalar airLevel = dict.get<scalar>("airLevel");
        tpAir = mesh.Cf() & down;   // -z [m], then the air's pressure [Pa]
        surfaceScalarField& pAir = tpAir.ref();
        pAir.dimensions().reset(dimPressure);
        pAir.primitiveFieldRef() =
            pSurface + airWeight*(airLevel + pAir.primitiveField());
        forAll(pAir.boundaryField(), patchi)
        {
            fvsPatchScalarField& pp = pAir.boundaryFieldRef()[patchi];
            pp = pSurface + airWeight*(airLevel + pp);
        }
    }
    scalar nuT = 0;
    forAll(nuS, facei)
    {
        const scalar pAir = tpAir.valid() ? tpAir()[facei] : pSurface;
        const scalar w = (sat == 1 ? alphaf[facei] : min(alphaf[facei]/sat, 1.0));
        sigf[facei] = w*ratio*max(pf[facei] - pAir, pFloor);
        law.viscosities(gammaDot[facei], sigf[facei], nuS[facei], nuT);
    }
    forAll(nuS.boundaryField(), patchi)
    {
        fvsPatchScalarField& pN = nuS.boundaryFieldRef()[patchi];
        fvsPatchScalarField& pS = sigf.boundaryFieldRef()[patchi];
        const fvsPatchScalarField& pG = gammaDot.boundaryField()[patchi];
        const fvsPatchScalarField& pA = alphaf.boundaryField()[patchi];
        const fvsPatchScalarField& pP = pf.boundaryField()[patchi];
        forAll(pN, i)
        {
            const scalar pAir = tpAir.valid()
              ? tpAir().boundaryField()[patchi][i] : pSurface;
            const scalar w = (sat == 1 ? pA[i] : min(pA[i]/sat, 1.0));
            pS[i] = w*ratio*max(pP[i] - pAir, pFloor);
            law.viscosities(pG[i], pS[i], pN[i], nuT);
        }
    }

    const dimensionedScalar rho
    (
        "rho", dynamic ? dimDensity : dimless, dynamic ? law.rho : 1.0
    );
    const surfaceScalarField coeff(rho*nuS);
    eqn += fvm::laplacian(coeff, U);
    if (transpose)
    {
        eqn += fvc::div(mesh.Sf() & (coeff*dev2(T(gradUf))));
    }
    // Width-averaged side walls of a long-section ("sideWallFriction" mu_w > 0,
    // "channelWidth" W): the two walls' Coulomb stress mu_w sigma' (the lateral
    // effective stress taken equal to sigma') over their area 2/W per unit
    // volume, against the velocity: the force density
    // -(2 mu_w sigma'/W) U/sqrt(|U|^2 + uR^2), uR = "sideWallVelocityFloor",
    // implicit through its secant coefficient. 0 (the default) adds nothing.
    const scalar muWall = dict.getOrDefault<scalar>("sideWallFriction", 0);
    if (!(muWall >= 0))
    {
        FatalIOErrorInFunction(dict)
            << "entry 'sideWallFriction' = " << muWall << " must be >= 0"
            << exit(FatalIOError);
    }
    if (muWall > 0)
    {
        const scalar width = dict.get<scalar>("channelWidth");
        const scalar uR = dict.get<scalar>("sideWallVelocityFloor");
        if (!(width > 0 && uR > 0))
        {
            FatalIOErrorInFunction(dict)
                << "entries 'channelWidth' = " << width
                << " and 'sideWallVelocityFloor' = " << uR << " must be > 0"
                << exit(FatalIOError);
        }
        const volScalarField sigC(fvc::average(sigf));
        volScalarField::Internal wallCoeff
        (
            IOobject("fricollSideWallCoeff", mesh.time().timeName(), mesh),
            mesh,
            dimensionedScalar(rho.dimensions()/dimTime, Zero)
        );
        const scalar perRho = dynamic ? 1.0 : 1.0/law.rho;
        forAll(wallCoeff, celli)
        {
            wallCoeff[celli] = perRho*2*muWall*sigC[celli]
               /(width*Foam::sqrt(magSqr(U[celli]) + uR*uR));
        }
        eqn -= fvm::Sp(wallCoeff, U);
    }
    if (mag(gDown) > 0)
    {
        volVectorField::Internal force
        (
            IOobject("fricollDownslopeWeight", mesh.time().timeName(), mesh),
            mesh,
            dimensionedVector(rho.dimensions()*dimAcceleration, Zero)
        );
        force.field() = (rho.value()*alpha.primitiveField())*gDown;
        eqn += force;
    }

    // A long-section unrolled along a bed whose slope varies ("bedSlopeX" [m]
    // increasing, "bedSlopeAngle" [deg], theta(x) piecewise linear, constant
    // beyond the ends): the box's own gravity (constant/g) is the normal
    // component g cos(boxSlope); the suspension gets the rest of its weight
    // as a body force alpha rho g (sin(theta) e_x - (cos(theta) - cos(boxSlope))
    // e_y), as downslopeGravity does for a single slope (the air gets none).
    if (dict.found("bedSlopeX"))
    {
        const scalarList xs(dict.get<scalarList>("bedSlopeX"));
        const scalarList ths(dict.get<scalarList>("bedSlopeAngle"));
        const scalar gBed = dict.get<scalar>("bedGravity");
        const scalar thBox = degToRad(dict.get<scalar>("boxSlope"));
        bool ok = (xs.size() >= 1 && xs.size() == ths.size());
        for (label i = 1; ok && i < xs.size(); ++i)
        {
            ok = (xs[i] > xs[i - 1]);
        }
        if (!ok)
        {
            FatalIOErrorInFunction(dict)
                << "entries 'bedSlopeX' " << xs << " and 'bedSlopeAngle' " << ths
                << ": equal lengths, at least one point, x increasing"
                << exit(FatalIOError);
        }
        volVectorField::Internal weight
        (
            IOobject("fricollBedWeight", mesh.time().timeName(), mesh),
            mesh,
            dimensionedVector(rho.dimensions()*dimAcceleration, Zero)
        );
        const vectorField& C = mesh.C().primitiveField();
        const scalarField& a = alpha.primitiveField();
        forAll(weight, celli)
        {
            const scalar x = C[celli].x();
            scalar th = ths[0];
            if (x >= xs.last())
            {
                th = ths.last();
            }
            else if (x > xs[0])
            {
                label i = 1;
                while (xs[i] < x)
                {
                    ++i;
                }
                const scalar f = (x - xs[i - 1])/(xs[i] - xs[i - 1]);
                th = ths[i - 1] + f*(ths[i] - ths[i - 1]);
            }
            const scalar t = degToRad(th);
            weight[celli] = (rho.value()*a[celli]*gBed)
               *vector(Foam::sin(t), -(Foam::cos(t) - Foam::cos(thBox)), 0);
        }
        eqn += weight;
    }

    writtenField(mesh, "nuGranular", dimViscosity) = fvc::average(nuS);
    writtenField(mesh, "sigmaEff", dimPressure) = fvc::average(sigf);
    writtenField(mesh, "shearRate", dimless/dimTime) =
        Foam::sqrt(2.0)*mag(symm(gradU));
}


//- Air percolating up through dry grains ("percolationVelocity" w > 0 [m/s],
//  0 or absent: nothing). VOF keeps any air the flow closes over (at the
//  foot of a collapsing column, under an overriding front) as a pocket; the
//  air between real dry grains leaves it through the pores, at the Darcy
//  flux w of the grains' buoyant weight (docs/model.md section 13). Once per
//  time step, in every column of cells along "columnDirection", suspension
//  moves down through each face between cells, upper u and lower l, by the
//  volume flux w max(2 alpha_u - 1, 0) (1 - alpha_l) (explicit, upwind:
//  nothing where the air is above the suspension, the ordinary free surface,
//  nor from the half-filled cells of a steep diffuse surface, where the air
//  is beside the grains), sub-cycled so that w dt/h <= 1/2 (alpha stays in
//  [0, 1]). The suspension's volume is moved, never made or lost. The
//  mixture's density "rho" and the second phase fraction "secondAlphaField"
//  follow.
inline void percolateAir(const dictionary& dict, const fvMesh& mesh)
{
    const scalar w = dict.getOrDefault<scalar>("percolationVelocity", 0);
    if (!(w >= 0))
    {
        FatalIOErrorInFunction(dict)
            << "entry 'percolationVelocity' = " << w << " must be >= 0"
            << exit(FatalIOError);
    }
    static label lastIndex = -1;
    const Time& runTime = mesh.time();
    if (w == 0 || runTime.timeIndex() == lastIndex)
    {
        return;
    }
    lastIndex = runTime.timeIndex();
    const GravityColumns& columns = meshColumns(mesh, dict);
    volScalarField& alpha = const_cast<volScalarField&>
    (
        mesh.lookupObject<volScalarField>(dict.get<word>("alphaField"))
    );
    scalarField& a = alpha.primitiveFieldRef();
    const scalarField& h = columns.height;
    const labelList& order = columns.order;
    const labelList& start = columns.start;
    const scalar dt = runTime.deltaTValue();
    const label nSub =
        max(label(1), label(std::ceil(2*w*dt/max(gMin(h), VSMALL))));
    const scalar dts = dt/nSub;
    scalar moved = 0;
    for (label c = 0; c + 1 < start.size(); ++c)
    {
        for (label s = 0; s < nSub; ++s)
        {
            // top to bottom, each face's flux from the values as they stand
            // (the cell above may have gained from its own upper face)
            for (label i = start[c]; i + 1 < start[c + 1]; ++i)
            {
                const label up = order[i];
                const label lo = order[i + 1];
                const scalar au = min(max(a[up], scalar(0)), scalar(1));
                const scalar al = min(max(a[lo], scalar(0)), scalar(1));
                // the upper cell's weight max(2 alpha_u - 1, 0): none from
                // the half-filled cells of a steep diffuse surface, where the
                // air is beside the grains, not under them
                const scalar f = w*dts*max(2*au - 1, scalar(0))*(1 - al);   // [m]
                if (f > 0)
                {
                    const scalar fMax = min(au*h[up], (1 - al)*h[lo]);
                    const scalar df = min(f, fMax);
                    a[up] -= df/h[up];
                    a[lo] += df/h[lo];
                    moved += df*mesh.V()[lo]/h[lo];
                }
            }
        }
    }
    if (mesh.foundObject<volScalarField>("rho"))
    {
        volScalarField& rho =
            const_cast<volScalarField&>(mesh.lookupObject<volScalarField>("rho"));
        const scalar rho1 = dict.get<scalar>("mixtureDensity");
        const scalar rho2 = dict.get<scalar>("airDensity");
        rho.primitiveFieldRef() = rho1*a + rho2*(1 - a);
        rho.correctBoundaryConditions();
    }
    alpha.correctBoundaryConditions();
    const word second(dict.getOrDefault<word>("secondAlphaField", word::null));
    if (!second.empty() && mesh.foundObject<volScalarField>(second))
    {
        volScalarField& alpha2 =
            const_cast<volScalarField&>(mesh.lookupObject<volScalarField>(second));
        alpha2 = 1.0 - alpha;
    }
    Info<< "fricoll: percolation " << returnReduce(moved, sumOp<scalar>())
        << " m^3 in " << nSub << " sub-steps" << nl;
}


//- Once per time step of a free-surface scenario: the discharge per unit
//  width int(alpha U & e) dV / bedArea [m^2/s] and the suspension volume
//  int(alpha) dV [m^3], printed as "fricoll: time T discharge q volume V"
inline void reportScenario
(
    const dictionary& dict,
    const fvMesh& mesh,
    const volVectorField& U
)
{
    static label lastIndex = -1;
    const Time& runTime = mesh.time();
    if (runTime.timeIndex() == lastIndex)
    {
        return;
    }
    lastIndex = runTime.timeIndex();
    vector e(dict.get<vector>("flowDirection"));
    e /= mag(e);
    const scalar area = dict.get<scalar>("bedArea");
    const volScalarField& alpha =
        mesh.lookupObject<volScalarField>(dict.get<word>("alphaField"));
    const scalarField& a = alpha.primitiveField();
    const scalar q = gSum(a*(e & U.primitiveField())*mesh.V().field())/area;
    const scalar vol = gSum(a*mesh.V().field());
    OStringStream os;
    os.precision(17);
    os  << "fricoll: time " << runTime.value() << " discharge " << q
        << " volume " << vol << " alpha " << gMin(a) << " " << gMax(a);
    Info<< os.str().c_str() << nl;
}

} // End namespace fricoll
} // End namespace Foam
