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
        const scalar theta = degToRad(positive(dict, "slope"));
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

} // End namespace fricoll
} // End namespace Foam
