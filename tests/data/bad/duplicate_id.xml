<scene version="3.0.0">
    <bsdf type="diffuse" id="white"/>
    <bsdf type="diffuse" id="white"/>
</scene>
